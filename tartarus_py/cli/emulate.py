"""`tartarus emulate`: the sharing sweep; its outputs (summary, claims, figure)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import (
    USAGE,
    add_fields,
    add_zenoh_fields,
    complete_only,
    config_flag,
    config_values,
    default_out,
    progress,
    resumable,
    trace_hint,
)
from tartarus_py.config import (
    EMULATE_TABLE,
    RUN_FIELDS,
    SWEEP_FIELDS,
    ZENOH_FIELDS,
    sweep_from_mapping,
)

__all__ = ["add_parser"]


def add_parser(sub: Any) -> None:
    emu = sub.add_parser(
        "emulate",
        usage=USAGE,
        help="run the sharing emulator sweep",
        description="Run the sharing sweep: for each N, scheme and iPkt count, "
        "--runs runs; write config.toml, runs.jsonl, summary.csv and the figure.",
    )
    config_flag(emu)
    emu.add_argument("--quiet", action="store_true", help="no progress bar")
    add_fields(emu.add_argument_group("sweep"), SWEEP_FIELDS)
    add_fields(emu.add_argument_group("run parameters (docs/interpretations.md)"), RUN_FIELDS)
    add_zenoh_fields(emu, ZENOH_FIELDS)
    emu.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.stats import check_claims, claim_lines
    from tartarus_py.backends.zenoh.session import ZenohError
    from tartarus_py.experiments.orgate.outputs import format_summary, write_outputs
    from tartarus_py.experiments.orgate.runs import run_sweep
    from tartarus_py.experiments.rows import lag_warning

    cfg = sweep_from_mapping(config_values(args, EMULATE_TABLE))
    out = Path(cfg.out) if cfg.out else default_out()
    code, rows = resumable(
        lambda: run_sweep(cfg, out, progress("emulate", args.quiet)),
        out / "runs.jsonl",
        out,
        (ZenohError,),
    )
    if code:
        return code
    warning = lag_warning(rows)
    hint = trace_hint(rows, out)
    rows = complete_only(rows, out)
    if not rows:
        print(f"results: {out}/runs.jsonl")
        return 0
    summary = write_outputs(rows, out)
    if warning:
        print(f"tartarus: {warning}", file=sys.stderr)
    print(format_summary(summary))
    claims = check_claims(rows)
    if claims:
        print('\nClaims (docs/architecture.md, "Claims"), over the runs of each cell:')
        for line in claim_lines(claims):
            print("  " + line)
    files = "config.toml, runs.jsonl, summary.csv, figure.png, figure.svg, figure.csv"
    print(f"\nresults: {out}/  ({files})")
    if hint:
        print(hint)
    return 0
