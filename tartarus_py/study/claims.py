"""Testing a study's claims on its runs (docs/study.md, "Verdicts"): one `ClaimRow` per claim
and condition, the rows of claims.csv.

Verdicts: `holds` (the protocol's test passes at α, after Holm's correction across the
confirmatory family for a confirmatory claim, or an existence rate reaches its fixed
threshold), `reversed` (the same test is significant the other way), `fails` (the test ran
and neither), `not reproduced` (the behaviour the claim is about never occurred in any run,
or no run could measure it: nothing to test). An existence claim whose negative control also
reaches the threshold is a `mechanism check`, not evidence; a claim the protocol marks
structural (true by how the learner is built, such as S2 growing more antibodies than S1) is
`structural`, never evidence, and so is a row against a control marked structural.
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

__all__ = ["COLUMNS", "ClaimRow", "adjust", "evaluate", "sensitivity_claims"]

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
    seed: str = "pooled"  # the base seed the row tests, or every seed pooled
    hl: float | None = None  # Hodges–Lehmann shift, and the interval its test gives
    hl_low: float | None = None
    hl_high: float | None = None
    p_other: float | None = None  # the test in the other direction
    p_holm: float | None = None  # Holm-adjusted across the confirmatory family
    q_fdr: float | None = None  # Benjamini–Hochberg q across the same family
    dropped: int = 0  # pairs left out because one of the two runs had no value
    power: float | None = None  # the development runs' estimate at this run count
    seeds_agree: str = ""  # seeds whose own effect points the claimed way, of all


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

    def row(
        o: inference.Outcome, verdict: str, cond: str, rl: str, ma: Any, mb: Any, dropped: int = 0
    ) -> ClaimRow:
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
            hl=o.hl,
            hl_low=o.hl_low,
            hl_high=o.hl_high,
            p_other=o.p_other,
            dropped=dropped,
            power=claim.power,
        )

    alpha, boot = protocol.alpha, protocol.bootstrap
    own = "structural" if claim.structural else "evidence"

    def absent(*vals: list[float]) -> bool:
        every = [v for vs in vals for v in vs]
        return not every or (claim.absent is not None and all(v == claim.absent for v in every))

    if claim.test in ("paired", "unpaired", "one-sample"):
        av = [v for v in a.values()]
        dropped = 0
        if claim.test == "one-sample":
            o = inference.one_sample(
                av, claim.mu, claim.alternative, boot, _seed(claim, label), alpha
            )
            bv: list[float] = []
        elif claim.test == "paired":
            b = values(claim.b)
            keys = sorted(set(a) & set(b))
            dropped = _dropped(a, b)
            av, bv = [a[k] for k in keys], [b[k] for k in keys]
            o = inference.paired(av, bv, claim.alternative, boot, _seed(claim, label), alpha)
        else:
            bv = list(values(claim.b).values())
            o = inference.unpaired(av, bv, claim.alternative, boot, _seed(claim, label), alpha)
        if absent(av, bv) or o.p is None:
            verdict = "not reproduced"
        else:
            verdict = _verdict(o.p, o.p_other, alpha)
        mb = claim.mu if claim.test == "one-sample" else _mean(bv)
        return [row(o, verdict, label, _role(role, own), _mean(av), mb, dropped)]

    if claim.test == "trend":
        xs, ys = [], []
        value_of = factor or (lambda name: name)
        for name in claim.conditions:
            for v in values(name).values():
                xs.append(_x(value_of(name)))
                ys.append(v)
        o = inference.trend(xs, ys, claim.alternative, boot, _seed(claim, label), alpha)
        label = condition or " < ".join(claim.conditions)
        if o.p is None or absent(ys) or len(set(ys)) < 2:
            verdict = "not reproduced"  # no values, or all alike: nothing varies to trend
        else:
            verdict = _verdict(o.p, o.p_other, alpha)
        return [row(o, verdict, label, _role(role, own), None, None)]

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
        structural = c in claim.structural_controls
        if not structural:  # beating a control that cannot have it by construction is no test
            beaten &= verdict == "holds" and rc.effect is not None and rc.effect < claim.min_rate
        cond = f"{label} vs {c}"
        kind = "structural control" if structural else "control"
        controls.append(row(oc, verdict, cond, _role(role, kind), o.effect, rc.effect))
    if o.effect is None or o.effect == 0:
        verdict = "not reproduced"
    else:
        verdict = "holds" if o.effect >= claim.min_rate else "fails"
    kind = "evidence" if beaten or verdict != "holds" else "mechanism check"
    if claim.structural:
        kind = "structural"
    return [row(o, verdict, label, _role(role, kind), o.effect, None), *controls]


def _dropped(a: Values, b: Values) -> int:
    """Pairs left out because one of their two runs had no value (a run that never held a
    puck has no retention): counted, never hidden. Runs past the other condition's last one
    are no pair at all (conditions may have different run counts), so per seed only runs up
    to the shorter condition's last count."""
    out = 0
    for seed in {s for s, _ in a} | {s for s, _ in b}:
        ra = {r for s, r in a if s == seed}
        rb = {r for s, r in b if s == seed}
        if not ra or not rb:
            out += len(ra | rb)
            continue
        last = min(max(ra), max(rb))
        out += sum(1 for r in ra ^ rb if r <= last)
    return out


def _verdict(p: float, p_other: float | None, alpha: float) -> str:
    if p < alpha:
        return "holds"
    return "reversed" if p_other is not None and p_other < alpha else "fails"


def adjust(rows: list[ClaimRow], alpha: float) -> list[ClaimRow]:
    """Holm's correction (and Benjamini–Hochberg's q, for reference) across the confirmatory
    family: the pooled evidence rows of confirmatory claims that have a p-value. Their verdict
    is then decided on the adjusted p (and `reversed` on the other direction's, adjusted the
    same way); every other row keeps its own."""
    family = [
        i
        for i, r in enumerate(rows)
        if r.status == "confirmatory"
        and r.role == "evidence"
        and r.seed == "pooled"
        and r.p is not None
        and r.verdict != "not reproduced"
    ]
    if not family:
        return rows
    ps = [rows[i].p for i in family]
    holm, q = inference.holm(ps), inference.bh(ps)
    other = inference.holm(
        [rows[i].p_other if rows[i].p_other is not None else 1.0 for i in family]
    )
    out = list(rows)
    for k, i in enumerate(family):
        out[i] = dataclasses.replace(
            rows[i], p_holm=holm[k], q_fdr=q[k], verdict=_verdict(holm[k], other[k], alpha)
        )
    return out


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
