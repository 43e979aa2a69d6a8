"""A whole study (docs/study.md): the protocol's conditions and its sensitivity variants run
into DIR/runs/, then every claim tested on them.

Conditions with equal parameters share one folder (a sensitivity value equal to the default is
the base condition's runs, not new ones). `--seeds development` runs the protocol on the
development seeds instead: everything it reports is then exploratory.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tartarus_py.analysis.measures import measure
from tartarus_py.config import ConfigError, learn_to_toml_mapping, to_toml_mapping
from tartarus_py.config.executor import Executor
from tartarus_py.study.claims import ClaimRow, adjust, evaluate, sensitivity_claims
from tartarus_py.study.execute import Unit, prepare, run_units
from tartarus_py.study.protocol import Condition, Protocol, check_condition

__all__ = ["StudyResult", "run_study"]


@dataclass
class StudyResult:
    protocol: Protocol
    seeds: tuple[int, ...]
    exploratory: str  # why every result is exploratory ('' when the protocol's seeds ran)
    rows: list[ClaimRow]
    sensitivity: list[tuple[str, str, Any, ClaimRow]]  # (param, claim, value, row)
    units: dict[str, list[Unit]]  # condition name -> its units, one per seed
    ran: int = 0
    conditions: dict[str, Condition] = field(default_factory=dict)
    # metric -> (condition -> {(base seed, run): value}): what the claims were tested on
    lookup: Callable[[str], Callable[[str], dict[tuple[int, int], float]]] | None = None


def _all_conditions(protocol: Protocol) -> dict[str, Condition]:
    """The protocol's conditions, and every sensitivity variant of those its claims use (with
    the sensitivity's run count)."""
    conds = dict(protocol.conditions)  # every condition the protocol names runs
    for s in protocol.sensitivity:
        by_id = {c.id: c for c in protocol.claims}
        for value in s.values:
            for name in dict.fromkeys(n for cid in s.claims for n in by_id[cid].uses()):
                c = protocol.conditions[name].with_param(s.param, value)
                conds.setdefault(c.name, dataclasses.replace(c, runs=s.runs))
    return conds


def _config_key(c: Condition) -> tuple:
    """What a condition's runs depend on: its resolved config, without the set's shape."""
    cfg = check_condition(c)
    mapping = learn_to_toml_mapping(cfg) if c.experiment == "learn" else to_toml_mapping(cfg)
    shape = ("runs", "seed", "jobs", "executor", "out")
    kept = {k: repr(v) for k, v in mapping.items() if k not in shape}
    return (c.experiment, tuple(sorted(kept.items())))


def points_claimed_way(r: ClaimRow, claim: Any) -> bool:
    """A seed's own row agrees with its claim: the Hodges–Lehmann shift (else the effect, τ
    for a trend) on the claimed side, or an existence rate at its threshold."""
    if claim.test == "rate":
        return r.effect is not None and r.effect >= claim.min_rate
    v = r.hl if r.hl is not None else r.effect
    if v is None:
        return False
    return v > 0 if claim.alternative == "greater" else v < 0


def _seed_rule(r: ClaimRow, need: int) -> ClaimRow:
    """A pooled verdict that holds stands only if enough seeds agree (the protocol's
    `verdict.seeds_agree`); otherwise it fails, its seeds_agree column saying why."""
    if r.seed != "pooled" or r.verdict != "holds" or not r.seeds_agree:
        return r
    agree = int(r.seeds_agree.split("/")[0])
    return r if agree >= need else dataclasses.replace(r, verdict="fails")


def run_study(
    protocol: Protocol,
    out: Path,
    jobs: int = 0,
    progress: Callable[[int, int], Any] | None = None,
    seeds: str | tuple[int, ...] = "confirmation",
    executor: Executor | None = None,
    exploratory: str = "",
) -> StudyResult:
    """Run what is missing in `out` (on `executor`: the pool by default) and test every
    claim. `seeds`: the protocol's 'confirmation' or 'development' seeds, or seeds given;
    every result is exploratory (`exploratory` says why) unless they are its confirmation
    seeds."""
    if isinstance(seeds, tuple):
        base_seeds = seeds
        # the protocol's seed rule, as far as these seeds can meet it
        agree = min(protocol.seeds_agree, len(seeds))
        protocol = dataclasses.replace(protocol, seeds_agree=agree)
        if set(seeds) != set(protocol.confirmation):
            other = f"it ran on seeds {', '.join(map(str, seeds))}, not the protocol's"
            exploratory = "; ".join(filter(None, (exploratory, other + " confirmation seeds")))
    elif seeds == "confirmation":
        base_seeds = protocol.confirmation
    else:
        base_seeds = protocol.development
        dev = "this study ran on the development seeds"
        exploratory = "; ".join(filter(None, (exploratory, dev)))
    conds = _all_conditions(protocol)
    for c in conds.values():
        if dict(c.params).get("controller") == "both":
            raise ConfigError(
                f"condition {c.name!r}: controller 'both' (give each controller a condition, "
                "so claims can pair them)"
            )
    # One folder per distinct resolved config: conditions that mean the same runs (a default
    # spelled out, a sensitivity value equal to the default) share them.
    canonical: dict[tuple, Condition] = {}
    key_of = {n: _config_key(c) for n, c in conds.items()}
    for n, c in conds.items():
        first = canonical.setdefault(key_of[n], c)
        canonical[key_of[n]] = dataclasses.replace(first, runs=max(first.runs, c.runs))
    units_of = {key: prepare([c], base_seeds, out) for key, c in canonical.items()}
    ran = run_units([u for us in units_of.values() for u in us], jobs, progress, executor)
    by_name = {n: units_of[key_of[n]] for n in conds}
    runs_of = {n: c.runs for n, c in conds.items()}
    cache: dict[tuple[str, str], dict[tuple[int, int], float]] = {}

    def lookup(metric: str) -> Callable[[str], dict[tuple[int, int], float]]:
        """condition name -> {(seed, run): the metric of that run}, for its first `runs` runs."""

        def values(name: str) -> dict[tuple[int, int], float]:
            if (name, metric) not in cache:
                found: dict[tuple[int, int], float] = {}
                for u in by_name[name]:
                    m = measure(metric, u.condition.experiment)
                    evs = u.events()
                    for r in u.rows():
                        v = m.of(r, evs.get(r["run"], {})) if r["run"] < runs_of[name] else None
                        if v is not None:
                            found[(u.seed, r["run"])] = float(v)
                cache[(name, metric)] = found
            return cache[(name, metric)]

        return values

    def factor_of(name: str, claim: Any) -> Any:
        return dict(conds[name].params).get(claim.factor)

    status = "exploratory" if exploratory else None
    rows: list[ClaimRow] = []
    for claim in protocol.claims:
        look = lookup(claim.metric)
        factor = lambda n, cl=claim: factor_of(n, cl)  # noqa: E731
        pooled = evaluate(claim, look, protocol, status=status, factor=factor)
        per = []
        if len(base_seeds) > 1:  # the claim's own row on each seed's runs alone
            for sd in base_seeds:
                only = lambda n, sd=sd, look=look: {k: v for k, v in look(n).items() if k[0] == sd}  # noqa: E731
                r = evaluate(claim, only, protocol, status=status, factor=factor)[0]
                per.append(dataclasses.replace(r, seed=str(sd)))
            agree = sum(points_claimed_way(r, claim) for r in per)
            pooled[0] = dataclasses.replace(pooled[0], seeds_agree=f"{agree}/{len(per)}")
        rows += pooled + per
    rows = adjust(rows, protocol.alpha)
    if len(base_seeds) > 1:
        rows = [_seed_rule(r, protocol.seeds_agree) for r in rows]
    sens: list[tuple[str, str, Any, ClaimRow]] = []
    for s in protocol.sensitivity:
        for value, claim, names in sensitivity_claims(protocol, s):
            look = lookup(claim.metric)
            varied = lambda n, names=names, look=look: look(names.get(n, n))  # noqa: E731
            for r in evaluate(
                claim,
                varied,
                protocol,
                condition=f"{s.param}={value}",
                role="sensitivity",
                status="exploratory",
                factor=lambda n, cl=claim: factor_of(n, cl),
            ):
                sens.append((s.param, claim.id, value, r))
    return StudyResult(
        protocol,
        base_seeds,
        exploratory,
        rows,
        sens,
        by_name,
        ran,
        conds,
        lookup,
    )
