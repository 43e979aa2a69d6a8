"""Summaries over runs and the statistical checks of the paper's claims (docs/architecture.md,
"Claims").

Pure functions over runs.jsonl rows. η of a censored run is unknown but larger than the cap, so
rank tests treat it as +inf (worse than every converged run) rather than dropping it.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from statistics import fmean, stdev
from typing import Any

from tartarus_py.results.variants import AXES, variant

__all__ = [
    "AXES",
    "Claim",
    "check_claims",
    "claim_lines",
    "group_rows",
    "label",
    "summarize",
    "variant",
]

Key = tuple[int, str, int, tuple[str, ...]]

_ORDER = {"bcast": 0, "none": 1, "ipkt": 2}


def group_rows(rows: list[dict[str, Any]]) -> dict[Key, list[dict[str, Any]]]:
    """Rows by (nodes, scheme, ipkts, variant): per N bcast, then the no-sharing control, then
    ipkt, variants in the order the rows first show them, iPkt counts ascending."""
    groups: dict[Key, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["nodes"], row["scheme"], row["ipkts"], variant(row))].append(row)
    first = {k: i for i, k in reversed(list(enumerate(k[3] for k in groups)))}  # sweep order
    order = sorted(
        groups, key=lambda k: (k[0], _ORDER.get(k[1], len(_ORDER)), k[1], first[k[3]], k[2])
    )
    return {k: sorted(groups[k], key=lambda r: r["run"]) for k in order}


def _varied(keys: Any) -> list[int]:
    """Which axes take more than one value among these cells (their values go in labels)."""
    seen: list[set[str]] = [set() for _ in AXES]
    for k in keys:
        for i, v in enumerate(k[3]):
            if v:
                seen[i].add(v)
    return [i for i, vs in enumerate(seen) if len(vs) > 1]


def label(scheme: str, ipkts: int, values: tuple[str, ...] = ()) -> str:
    """'b-cast', 'no sharing' or 'iPkt-2', then the variant's values given (`random`)."""
    if scheme == "bcast":
        head = "b-cast"
    else:
        head = "no sharing" if scheme == "none" else f"iPkt-{ipkts}"
    return " ".join((head, *(v for v in values if v)))


def _mean_sd(values: list[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return fmean(values), (stdev(values) if len(values) > 1 else 0.0)


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (N, scheme, iPkts, variant): means and sds over runs; η over uncensored
    runs only, next to t90 (from the run's start) and η through sharing (over the rows that
    carry lineage)."""
    out = []
    groups = group_rows(rows)
    varied = _varied(groups)
    for (n, scheme, x, values), rs in groups.items():
        gamma, gamma_sd = _mean_sd([r["gamma"] for r in rs])
        etas = [r["eta"] for r in rs if not r["censored"]]
        eta, eta_sd = _mean_sd(etas)
        t_first = [r["t_first"] for r in rs if r["t_first"] is not None]
        tracked = [r for r in rs if r.get("censored_lineage") is not None]
        eta_lin, eta_lin_sd = _mean_sd(
            [r["eta_lineage"] for r in tracked if r["eta_lineage"] is not None]
        )
        by_sharing = [r["solved_by_sharing"] for r in tracked]
        out.append(
            {
                "nodes": n,
                "scheme": scheme,
                "ipkts": x,
                **{a: v for a, v in zip(AXES, values, strict=True)},
                "label": label(scheme, x, tuple(values[i] for i in varied)),
                "runs": len(rs),
                "gamma_mean": gamma,
                "gamma_sd": gamma_sd,
                "eta_mean": eta,
                "eta_sd": eta_sd,
                "t90_mean": _mean_sd([r["t90"] for r in rs if not r["censored"]])[0],
                "censored": sum(r["censored"] for r in rs),
                "eta_lineage_mean": eta_lin,
                "eta_lineage_sd": eta_lin_sd,
                "censored_lineage": sum(r["censored_lineage"] for r in tracked)
                if tracked
                else None,
                "solved_by_sharing_mean": fmean(by_sharing) if by_sharing else None,
                "families_mean": fmean(r["families"] for r in tracked) if tracked else None,
                "t_first_mean": fmean(t_first) if t_first else None,
                "bytes_per_node": fmean(r["bytes"] for r in rs) / n,
                "energy_j_per_node": fmean(r["energy_j"] for r in rs) / n,
            }
        )
    return out


@dataclass(frozen=True)
class Claim:
    """One checked statement at one N, with its test and p-value."""

    nodes: int
    claim: str
    test: str
    p: float
    holds: bool

    def line(self, width: int = 42) -> str:
        verdict = "holds" if self.holds else "NOT shown"
        return f"N={self.nodes:<5} {self.claim:<{width}} {self.test:<28} p={self.p:.2g}  {verdict}"


def claim_lines(claims: list[Claim]) -> list[str]:
    """The claims' console lines, their columns as wide as the longest claim (a variant's
    label lengthens it) so that the test and p stay aligned."""
    width = max([42, *(len(c.claim) for c in claims)])
    return [c.line(width) for c in claims]


def _eta(row: dict[str, Any]) -> float:
    return math.inf if row["censored"] else row["eta"]


def _but_policy(values: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(v for a, v in zip(AXES, values, strict=True) if a != "policy")


def check_claims(rows: list[dict[str, Any]], alpha: float = 0.05) -> list[Claim]:
    """Claim 1: γ_avg(iPkt-x) < γ_avg(b-cast) for every x (one-sided Mann–Whitney).
    Claim 2: more iPkts -> lower η and higher γ_avg (one-sided Kendall τ trend over the runs)."""
    from scipy import stats  # here: importing scipy.stats costs redrawing a figure a second

    groups = group_rows(rows)
    varied = _varied(groups)
    claims: list[Claim] = []

    def named(x: int, values: tuple[str, ...], scheme: str = "ipkt") -> str:
        return label(scheme, x, tuple(values[i] for i in varied))

    for n in sorted({k[0] for k in groups}):
        cells = {k: rs for k, rs in groups.items() if k[0] == n}
        # per variant of the runs b-cast makes (every axis but the policy) ...
        for base in dict.fromkeys(k[3] for k in cells if k[1] == "bcast"):
            bcast = cells[(n, "bcast", 0, base)]
            for (_, scheme, x, values), rs in cells.items():
                if scheme != "ipkt" or _but_policy(values) != _but_policy(base):
                    continue
                p = stats.mannwhitneyu(
                    [r["gamma"] for r in rs], [r["gamma"] for r in bcast], alternative="less"
                ).pvalue
                claims.append(
                    Claim(
                        n,
                        f"gamma({named(x, values)}) < gamma({named(0, base, 'bcast')})",
                        "Mann-Whitney, 1-sided",
                        float(p),
                        bool(p < alpha),
                    )
                )
        # ... and over the iPkt counts of each variant of the iPkt runs
        for values in dict.fromkeys(k[3] for k in cells if k[1] == "ipkt"):
            ipkt = {k[2]: rs for k, rs in cells.items() if k[1] == "ipkt" and k[3] == values}
            if len(ipkt) < 2:
                continue
            xs = [x for x, rs in ipkt.items() for _ in rs]
            which = " ".join(values[i] for i in varied if values[i])
            for name, vals, alt in (
                ("eta falls as iPkts grow", [_eta(r) for rs in ipkt.values() for r in rs], "less"),
                (
                    "gamma rises as iPkts grow",
                    [r["gamma"] for rs in ipkt.values() for r in rs],
                    "greater",
                ),
            ):
                finite = [v for v in vals if math.isfinite(v)]
                top = (max(finite) if finite else 0.0) + 1.0
                vals = [v if math.isfinite(v) else top for v in vals]
                p = stats.kendalltau(xs, vals, alternative=alt).pvalue
                p = 1.0 if math.isnan(p) else float(p)
                text = f"{name} ({which})" if which else name
                claims.append(Claim(n, text, "Kendall tau trend, 1-sided", p, bool(p < alpha)))
    return claims
