"""`tartarus study`: run a protocol's conditions and test its claims (docs/study.md)."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import default_out, progress, resumable
from tartarus_py.config.fields import SHARED

__all__ = ["add_parser"]


def _plan(protocol: Any, res: Any, out: Path) -> int:
    """--plan-runs: each confirmatory claim's runs per seed for the power target."""
    from tartarus_py.study.power import check_plan, plan_runs
    from tartarus_py.study.report import write_power

    rows = plan_runs(protocol, res.lookup, len(protocol.confirmation))
    print(write_power(protocol, rows, out / "power.csv"))
    check_plan(protocol, rows)  # one line and status 2 if a claim cannot reach the target
    print(f"\nresults: {out}/power.csv")
    return 0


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
    study.add_argument("--preset", help="a protocol shipped with tartarus-py: paper")
    study.add_argument("--out", default="", help="results folder (default: a new one)")
    study.add_argument("--jobs", type=int, default=0, help="worker processes (0: one per core)")
    study.add_argument("--executor", default="pool", help=SHARED["executor"]().metadata["help"])
    study.add_argument(
        "--runs",
        type=int,
        default=0,
        help="a quick look: this many runs per condition on the first confirmation seed, "
        "without the sensitivity grid (the full study then runs nothing twice)",
    )
    study.add_argument(
        "--seeds",
        choices=("confirmation", "development"),
        default="confirmation",
        help="the protocol's confirmation seeds (default) or its development seeds (every "
        "result is then exploratory: for tuning, never for confirming)",
    )
    study.add_argument(
        "--plan-runs",
        action="store_true",
        help="run the protocol on its development seeds and work out, for each confirmatory "
        "claim, the runs per confirmation seed that reach the protocol's power target after "
        "correction (writes power.csv; docs/study.md, 'Power')",
    )
    study.add_argument("--quiet", action="store_true", help="no progress bar")
    study.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.config import ConfigError
    from tartarus_py.config.executor import parse_executor
    from tartarus_py.study.protocol import load_protocol, preset
    from tartarus_py.study.report import write_report
    from tartarus_py.study.run import run_study

    if bool(args.protocol) == bool(args.preset):
        raise ConfigError("give a protocol file or --preset NAME (one of them)")
    if args.runs < 0 or args.jobs < 0:
        raise ConfigError("--runs and --jobs must be >= 0")
    executor = parse_executor(args.executor)
    protocol = load_protocol(args.protocol or preset(args.preset))
    if args.runs:
        # A quick look: N runs per condition on the first confirmation seed, without the
        # sensitivity grid; it reads effects, not verdicts (its folders are the full study's)
        protocol = dataclasses.replace(
            protocol.with_runs(args.runs),
            confirmation=protocol.confirmation[:1],
            sensitivity=(),
            seeds_agree=1,
        )
    out = Path(args.out) if args.out else default_out("study-")
    t0 = time.monotonic()
    bar = progress(f"study {protocol.name}", args.quiet)
    seeds = "development" if args.plan_runs else args.seeds
    todo = protocol
    if args.plan_runs:  # only what sizing needs: the confirmatory family and its conditions
        from tartarus_py.study.power import family

        fam = family(protocol)
        used = {n for c in fam for n in c.uses()}
        conds = {k: v for k, v in protocol.conditions.items() if k in used}
        todo = dataclasses.replace(protocol, claims=tuple(fam), conditions=conds, sensitivity=())
    code, res = resumable(
        lambda: run_study(todo, out, args.jobs, bar, seeds, executor), out / "runs", out
    )
    if code:
        return code
    if args.plan_runs:
        return _plan(protocol, res, out)
    print(write_report(res, out, time.monotonic() - t0))
    print(f"\nresults: {out}/  (report.md, claims.csv, conditions.csv, sharing.csv, figures)")
    return 0
