"""`tartarus merge A B ... --out C`: emulation results folders of one sweep's parameters into
one (experiments/merge.py), with C's summary, figure and claims as `tartarus emulate` gives."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import add_fields, config_values
from tartarus_py.config import ConfigError
from tartarus_py.config.commands import MergeConfig, from_values

__all__ = ["add_parser"]

_TABLE = {f.name: f for f in dataclasses.fields(MergeConfig)}


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "merge",
        help="merge emulation results folders made under the same parameters into a new one",
        description="Merge `tartarus emulate` results folders that differ only in sizes, "
        "schemes, iPkt counts, runs or variants (--policy, --counting, --task, --learner) "
        "into a new folder: its runs, config.toml (the union), summary.csv, figure and "
        "claims. A run in several folders is kept from the first named.",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="results folders to merge (two or more)")
    add_fields(p, dataclasses.fields(MergeConfig))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.stats import check_claims, claim_lines
    from tartarus_py.cli.common import complete_only
    from tartarus_py.experiments.merge import merge
    from tartarus_py.experiments.orgate.outputs import format_summary, write_outputs

    out = Path(from_values(MergeConfig, config_values(args, _TABLE)).out)
    done = merge([Path(d) for d in args.dirs], out)
    for src, read, taken, twice, outside in done.sources:
        notes = [f"{taken} taken"]
        if twice:
            notes.append(f"{twice} already taken from a folder named before it")
        if outside:
            notes.append(f"{outside} outside its own config.toml (an older sweep's) left out")
        print(f"{src}: {read} runs: " + ", ".join(notes))
    if done.traces_missing:
        print(f"traces not copied (missing or not a plain file): {done.traces_missing}")
    rows = complete_only(done.rows, out)
    if not rows:
        raise ConfigError(f"the folders {', '.join(args.dirs)} hold no complete run to merge")
    print(format_summary(write_outputs(rows, out)))
    for line in claim_lines(check_claims(rows)):
        print("  " + line)
    print(f"\nresults: {out}/  (config.toml, runs.jsonl, summary.csv, figure.png, figure.svg)")
    return 0
