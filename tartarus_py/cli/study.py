"""`tartarus study`: run a protocol's conditions and test its claims (docs/study.md)."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import add_fields, config_values, default_out, progress, resumable
from tartarus_py.config.commands import StudyConfig, from_values

__all__ = ["add_parser"]

_TABLE = {f.name: f for f in dataclasses.fields(StudyConfig)}


def _plan(protocol: Any, res: Any, out: Path) -> int:
    """--plan-runs: each confirmatory claim's runs per seed for the power target."""
    from tartarus_py.study.power import check_plan, plan_runs
    from tartarus_py.study.report import write_power

    rows = plan_runs(protocol, res.lookup, len(protocol.confirmation))
    print(write_power(protocol, rows, out / "power.csv"))
    check_plan(protocol, rows)  # one line and status 2 if a claim cannot reach the target
    print(f"\nresults: {out}/power.csv")
    return 0


def _seeds(raw: str) -> str | tuple[int, ...]:
    """--seeds: a name of the protocol's seeds, or seeds given (comma-separated)."""
    from tartarus_py.config import ConfigError

    if raw in ("confirmation", "development"):
        return raw
    try:
        seeds = tuple(dict.fromkeys(int(s) for s in raw.split(",")))
    except ValueError:
        seeds = ()
    if not seeds or not all(0 <= s < 2**63 for s in seeds):
        raise ConfigError(
            f"--seeds: expected confirmation, development or seeds like 4242,777, got {raw!r}"
        )
    return seeds


def add_parser(sub: Any) -> None:
    study = sub.add_parser(
        "study",
        help="run a study protocol (hypotheses, metrics, tests, seeds fixed in advance) and "
        "report its claims",
        description="Read a protocol (TOML: hypotheses, metrics, tests, alpha, seeds and run "
        "counts), run every condition it names on the sim backend (resumable: the same --out "
        "goes on where it stopped), test every claim and write claims.csv, conditions.csv, "
        "sharing.csv, report.md and its figures.",
    )
    study.add_argument("protocol", nargs="?", help="the protocol file (or --preset)")
    add_fields(study, dataclasses.fields(StudyConfig))
    study.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.config import ConfigError
    from tartarus_py.config.executor import parse_executor
    from tartarus_py.study.protocol import load_protocol, preset
    from tartarus_py.study.report import write_report
    from tartarus_py.study.run import run_study

    a = from_values(StudyConfig, config_values(args, _TABLE))
    if bool(args.protocol) == bool(a.preset):
        raise ConfigError("give a protocol file or --preset NAME (one of them)")
    executor = parse_executor(a.executor)
    protocol = load_protocol(args.protocol or preset(a.preset))
    seeds = _seeds(a.seeds)
    why = ""
    if a.claims:
        if a.plan_runs:
            raise ConfigError("--claims: --plan-runs sizes the protocol's whole family")
        ids = tuple(dict.fromkeys(i.strip() for i in a.claims.split(",")))
        if not all(ids):
            raise ConfigError(f"--claims: expected claim ids, comma-separated, got {a.claims!r}")
        protocol = protocol.only(ids)
        why = f"only claims {', '.join(ids)} were tested (the protocol corrects over all of its)"
    if a.runs:
        # A quick look: N runs per condition on the first confirmation seed, without the
        # sensitivity grid; it reads effects, not verdicts (its folders are the full study's)
        protocol = dataclasses.replace(
            protocol.with_runs(a.runs),
            confirmation=protocol.confirmation[:1],
            sensitivity=(),
            seeds_agree=1,
        )
    out = Path(a.out) if a.out else default_out("study-")
    t0 = time.monotonic()
    bar = progress(f"study {protocol.name}", a.quiet)
    if a.plan_runs and seeds != "confirmation":
        raise ConfigError("--seeds: --plan-runs runs the development seeds, no others")
    seeds = "development" if a.plan_runs else seeds
    todo = protocol
    if a.plan_runs:  # only what sizing needs: the confirmatory family and its conditions
        from tartarus_py.study.power import family

        fam = family(protocol)
        used = {n for c in fam for n in c.uses()}
        conds = {k: v for k, v in protocol.conditions.items() if k in used}
        todo = dataclasses.replace(protocol, claims=tuple(fam), conditions=conds, sensitivity=())
    code, res = resumable(
        lambda: run_study(todo, out, a.jobs, bar, seeds, executor, why), out / "runs", out
    )
    if code:
        return code
    if a.plan_runs:
        return _plan(protocol, res, out)
    print(write_report(res, out, time.monotonic() - t0))
    files = [
        f
        for f in ("report.md", "claims.csv", "conditions.csv", "sharing.csv")
        if (out / f).exists()
    ]
    print(f"\nresults: {out}/  ({', '.join(files)}, figures)")
    return 0
