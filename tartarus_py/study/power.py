"""How many runs a confirmation needs (`tartarus study --plan-runs`; docs/study.md, "Power").

The development runs are taken as what the confirmation will meet: studies of n runs per
confirmation seed are simulated by drawing runs with replacement from them, each tested as the
claim's test is, at the Bonferroni level α/m of a family of m confirmatory claims (Holm's
first, strictest step), and the power is the share that holds. A claim's runs are the fewest,
on a grid, that reach the protocol's target power; a condition's, the most its claims need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from tartarus_py.analysis import inference
from tartarus_py.config import ConfigError
from tartarus_py.study.protocol import Claim, Protocol

__all__ = ["PowerRow", "check_plan", "family", "plan_runs"]

GRID = (5, 10, 15, 20, 25, 30, 40, 50, 60, 80, 100, 120, 150, 200, 250, 300, 400, 500)


@dataclass(frozen=True)
class PowerRow:
    claim: str
    test: str
    dev_runs: int  # development runs (pairs) the simulation draws from
    dev_effect: float | None  # their Hodges–Lehmann shift (a trend: Kendall's τ)
    alpha: float  # the level each simulated study is tested at
    runs_per_seed: int | None  # the fewest that reach the target; None: not within the cap
    power: float | None  # at runs_per_seed (at the cap when it is not reached)
    power_at_protocol: float | None  # at the protocol's own run count for the claim


def family(protocol: Protocol) -> list[Claim]:
    """The confirmatory claims whose verdict is a test at α (not rates, not structural)."""
    return [
        c
        for c in protocol.claims
        if c.status == "confirmatory" and c.test != "rate" and not c.structural
    ]


def _simulate(claim: Claim, values, n: int, alpha: float, sims: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    alt = claim.alternative
    if claim.test in ("paired", "one-sample"):
        a = values(claim.a)
        if claim.test == "paired":
            b = values(claim.b)
            d = np.array([a[k] - b[k] for k in sorted(set(a) & set(b))])
        else:
            d = np.array([v - claim.mu for v in a.values()])
        if len(d) < 2:
            return 0.0
        return inference.power(lambda s: inference._wilcoxon(s, alt), d, n, alpha, sims, seed)
    if claim.test == "unpaired":
        x, y = np.array(list(values(claim.a).values())), np.array(list(values(claim.b).values()))
        if len(x) < 2 or len(y) < 2:
            return 0.0
        hits = 0
        for _ in range(sims):
            sx, sy = x[rng.integers(0, len(x), n)], y[rng.integers(0, len(y), n)]
            hits += inference._mwu(sx, sy, alt) < alpha
        return hits / sims
    # trend: n runs per condition, each with its factor value
    pools = [(k, np.array(list(values(c).values()))) for k, c in enumerate(claim.conditions)]
    if any(len(p) < 2 for _, p in pools):
        return 0.0
    hits = 0
    for _ in range(sims):
        xs, ys = [], []
        for k, p in pools:
            xs += [k] * n
            ys += list(p[rng.integers(0, len(p), n)])
        res = stats.kendalltau(xs, ys, alternative=alt)
        hits += not math.isnan(res.pvalue) and res.pvalue < alpha
    return hits / sims


def _effect(claim: Claim, values) -> float | None:
    if claim.test == "trend":
        xs, ys = [], []
        for k, c in enumerate(claim.conditions):
            for v in values(c).values():
                xs.append(k)
                ys.append(v)
        return float(stats.kendalltau(xs, ys).statistic) if len(set(xs)) > 1 else None
    a = values(claim.a)
    if claim.test == "paired":
        b = values(claim.b)
        o = inference.paired(
            [a[k] for k in sorted(set(a) & set(b))],
            [b[k] for k in sorted(set(a) & set(b))],
            claim.alternative,
            200,
        )
    elif claim.test == "one-sample":
        o = inference.one_sample(list(a.values()), claim.mu, claim.alternative, 200)
    else:
        o = inference.unpaired(
            list(a.values()), list(values(claim.b).values()), claim.alternative, 200
        )
    return o.hl


def plan_runs(protocol: Protocol, lookup, seeds: int) -> list[PowerRow]:
    # Claims marked `unpowered` (their development effect is absent or points the other way)
    # are left out of the sizing: no run count would make them hold; they stay in the family.
    """Each family claim's runs per confirmation seed for the target power, from the
    development runs (`lookup`: metric -> condition -> values); `runs_per_seed` is None
    where the target is not reached within `power.max_runs` (see `check_plan`)."""
    fam = family(protocol)
    alpha = protocol.alpha / max(len(fam), 1)
    out = []
    for i, claim in enumerate(fam):
        if claim.unpowered:
            continue
        values = lookup(claim.metric)
        pool = values(claim.a) if claim.a else values(claim.conditions[0])
        found, reached = None, None
        grid = [g for g in GRID if g <= protocol.max_runs] or [protocol.max_runs]
        for g in grid:
            pw = _simulate(claim, values, g * seeds, alpha, protocol.power_sims, i)
            reached = pw
            if pw >= protocol.power_target:
                found = g
                break
        cond = protocol.conditions.get(claim.uses()[0])
        own = cond.runs if cond is not None else protocol.runs
        at_own = _simulate(claim, values, own * seeds, alpha, protocol.power_sims, i)
        row = PowerRow(
            claim.id, claim.test, len(pool), _effect(claim, values), alpha, found, reached, at_own
        )
        out.append(row)
    return out


def check_plan(protocol: Protocol, rows: list[PowerRow]) -> None:
    """A one-line ConfigError if a claim cannot reach the target power within the cap."""
    short = [r for r in rows if r.runs_per_seed is None]
    if short:
        r = short[0]
        raise ConfigError(
            f"claim {r.claim!r} cannot reach power {protocol.power_target:g} at α/m = "
            f"{r.alpha:.3g} within power.max_runs = {protocol.max_runs} runs per seed "
            f"({r.power:.2f} at the cap, from {r.dev_runs} development runs); raise the cap, "
            "add seeds or drop the claim from the confirmatory family"
        )
