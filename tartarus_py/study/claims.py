"""Testing a study's claims on its runs (docs/study.md, "Verdicts"): one `ClaimRow` per claim
and condition, the rows of claims.csv.

Verdicts: `holds` (the protocol's test passes at α, or an existence rate reaches its fixed
threshold), `fails` (the test ran and does not pass), `not reproduced` (the behaviour the
claim is about never occurred in any run, or no run could measure it: nothing to test). An
existence claim whose negative control also reaches the threshold is a `mechanism check`, not
evidence; its rows say so in `role`.
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from statistics import fmean
from typing import Any

from tartarus_py.analysis import inference
from tartarus_py.study.protocol import Claim, Protocol, Sensitivity

__all__ = ["COLUMNS", "ClaimRow", "evaluate", "sensitivity_claims"]

Values = dict[tuple[int, int], float]  # (base seed, run) -> value
Lookup = Callable[[str], Values]  # condition name -> its runs' values of the claim's metric


@dataclass(frozen=True)
class ClaimRow:
    claim: str
    paper: str
    condition: str
    verdict: str
    effect: float | None
    ci_low: float | None
    ci_high: float | None
    p: float | None
    runs: int
    seeds: str
    status: str
    role: str
    test: str
    metric: str
    mean_a: float | None
    mean_b: float | None
    hypothesis: str


COLUMNS = tuple(f.name for f in dataclasses.fields(ClaimRow))


def _seed(claim: Claim, condition: str) -> int:
    """The bootstrap's seed: fixed by the claim and condition, so a report is reproducible."""
    return zlib.crc32(f"{claim.id}/{condition}".encode())


def _mean(values: list[float]) -> float | None:
    return fmean(values) if values else None


def _x(value: Any) -> float:
    """A trend factor's value as a number ('10%' -> 10)."""
    return float(str(value).rstrip("%"))


def evaluate(
    claim: Claim,
    values: Lookup,
    protocol: Protocol,
    *,
    condition: str = "",
    role: str = "",
    status: str | None = None,
    factor: Callable[[str], Any] | None = None,
) -> list[ClaimRow]:
    """The rows of one claim over the conditions' values (module docstring)."""
    status = status or claim.status
    a = values(claim.a) if claim.a else {}
    seeds = sorted({s for s, _ in a} | {s for c in claim.uses() for s, _ in values(c)})
    base = {
        "claim": claim.id,
        "paper": claim.paper,
        "seeds": " ".join(map(str, seeds)),
        "status": status,
        "metric": claim.metric,
        "hypothesis": claim.hypothesis,
    }
    label = condition or (f"{claim.a} vs {claim.b}" if claim.b else claim.a)

    def row(o: inference.Outcome, verdict: str, cond: str, rl: str, ma: Any, mb: Any) -> ClaimRow:
        return ClaimRow(
            **base,
            condition=cond,
            verdict=verdict,
            effect=o.effect,
            ci_low=o.ci_low,
            ci_high=o.ci_high,
            p=o.p,
            runs=o.runs,
            role=rl,
            test=o.test,
            mean_a=ma,
            mean_b=mb,
        )

    alpha, boot = protocol.alpha, protocol.bootstrap

    def absent(*vals: list[float]) -> bool:
        every = [v for vs in vals for v in vs]
        return not every or (claim.absent is not None and all(v == claim.absent for v in every))

    if claim.test in ("paired", "unpaired", "one-sample"):
        av = [v for v in a.values()]
        if claim.test == "one-sample":
            o = inference.one_sample(av, claim.mu, claim.alternative, boot, _seed(claim, label))
            bv: list[float] = []
        elif claim.test == "paired":
            b = values(claim.b)
            keys = sorted(set(a) & set(b))
            av, bv = [a[k] for k in keys], [b[k] for k in keys]
            o = inference.paired(av, bv, claim.alternative, boot, _seed(claim, label))
        else:
            bv = list(values(claim.b).values())
            o = inference.unpaired(av, bv, claim.alternative, boot, _seed(claim, label))
        if absent(av, bv) or o.p is None:
            verdict = "not reproduced"
        else:
            verdict = "holds" if o.p < alpha else "fails"
        mb = claim.mu if claim.test == "one-sample" else _mean(bv)
        return [row(o, verdict, label, _role(role, "evidence"), _mean(av), mb)]

    if claim.test == "trend":
        xs, ys = [], []
        value_of = factor or (lambda name: name)
        for name in claim.conditions:
            for v in values(name).values():
                xs.append(_x(value_of(name)))
                ys.append(v)
        o = inference.trend(xs, ys, claim.alternative, boot, _seed(claim, label))
        label = condition or " < ".join(claim.conditions)
        if o.p is None or absent(ys) or len(set(ys)) < 2:
            verdict = "not reproduced"  # no values, or all alike: nothing varies to trend
        else:
            verdict = "holds" if o.p < alpha else "fails"
        return [row(o, verdict, label, _role(role, "evidence"), None, None)]

    # rate: an existence claim, then one row per negative control
    def hits(vals: Values) -> list[bool]:
        return [v >= 1.0 - 1e-9 for v in vals.values()]

    o = inference.rate(hits(a))
    controls = []
    beaten = True  # evidence only if it holds more often than under every control
    for c in claim.controls:
        ch = hits(values(c))
        oc = inference.versus_control(hits(a), ch, boot, _seed(claim, c))
        rc = inference.rate(ch)
        if oc.p is None or (not o.effect and not rc.effect):
            verdict = "not reproduced"  # nothing measured, or it never happens in either
        else:
            verdict = "holds" if oc.p < alpha else "fails"
        beaten &= verdict == "holds" and rc.effect is not None and rc.effect < claim.min_rate
        cond = f"{label} vs {c}"
        controls.append(row(oc, verdict, cond, _role(role, "control"), o.effect, rc.effect))
    if o.effect is None or o.effect == 0:
        verdict = "not reproduced"
    else:
        verdict = "holds" if o.effect >= claim.min_rate else "fails"
    kind = "evidence" if beaten or verdict != "holds" else "mechanism check"
    return [row(o, verdict, label, _role(role, kind), o.effect, None), *controls]


def _role(given: str, kind: str) -> str:
    """A row's role: the claim's own kind, within the sensitivity grid if it is a row of it."""
    if not given:
        return kind
    return given if kind in ("evidence", given) else f"{given}, {kind}"


def sensitivity_claims(
    protocol: Protocol, s: Sensitivity
) -> list[tuple[Any, Claim, dict[str, str]]]:
    """(value, claim, {condition: varied condition}) for every value and claim of `s`."""
    by_id = {c.id: c for c in protocol.claims}
    out = []
    for value in s.values:
        for cid in s.claims:
            claim = by_id[cid]
            names = {
                n: protocol.conditions[n].with_param(s.param, value).name for n in claim.uses()
            }
            out.append((value, claim, names))
    return out
