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
        default="confirmation",
        help="the protocol's 'confirmation' seeds (default), its 'development' seeds, or "
        "seeds of your own, comma-separated (4242,777); every result is exploratory unless "
        "they are the protocol's confirmation seeds",
    )
    study.add_argument(
        "--claims",
        metavar="ID,...",
        help="only these claims (and the conditions they read); their results are "
        "exploratory, since the protocol's correction is over all its claims",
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
    seeds = _seeds(args.seeds)
    why = ""
    if args.claims is not None:
        if args.plan_runs:
            raise ConfigError("--claims: --plan-runs sizes the protocol's whole family")
        ids = tuple(dict.fromkeys(i.strip() for i in args.claims.split(",")))
        if not all(ids):
            raise ConfigError(f"--claims: expected claim ids, comma-separated, got {args.claims!r}")
        protocol = protocol.only(ids)
        why = f"only claims {', '.join(ids)} were tested (the protocol corrects over all of its)"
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
    if args.plan_runs and seeds != "confirmation":
        raise ConfigError("--seeds: --plan-runs runs the development seeds, no others")
    seeds = "development" if args.plan_runs else seeds
    todo = protocol
    if args.plan_runs:  # only what sizing needs: the confirmatory family and its conditions
        from tartarus_py.study.power import family

        fam = family(protocol)
        used = {n for c in fam for n in c.uses()}
        conds = {k: v for k, v in protocol.conditions.items() if k in used}
        todo = dataclasses.replace(protocol, claims=tuple(fam), conditions=conds, sensitivity=())
    code, res = resumable(
        lambda: run_study(todo, out, args.jobs, bar, seeds, executor, why), out / "runs", out
    )
    if code:
        return code
    if args.plan_runs:
        return _plan(protocol, res, out)
    print(write_report(res, out, time.monotonic() - t0))
    files = [
        f
        for f in ("report.md", "claims.csv", "conditions.csv", "sharing.csv")
        if (out / f).exists()
    ]
    print(f"\nresults: {out}/  ({', '.join(files)}, figures)")
    return 0
