"""`tartarus learn`: learning runs on either backend; their outputs (table, claims, figures)."""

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
    LEARN_CONFIG_FIELDS,
    LEARN_FIELDS,
    LEARN_TABLE,
    ZENOH_FIELDS,
    learn_from_mapping,
)

__all__ = ["add_parser"]


def add_parser(sub: Any) -> None:
    learn = sub.add_parser(
        "learn",
        usage=USAGE,
        help="train the immune learner (or the single-controller baseline) on robots",
        description="Train robots on scenario S1, S2 or S3 for --runs runs, then test them, on "
        "the sim backend or as processes over zenoh, on simulated, emulated or real NXT "
        "bodies; write config.toml, runs.jsonl, events.jsonl, summary.csv and the figures "
        "(evolution-selection curve, repertoire, test trajectory).",
    )
    config_flag(learn)
    learn.add_argument("--quiet", action="store_true", help="no progress bar")
    add_fields(learn.add_argument_group("runs"), LEARN_CONFIG_FIELDS)
    add_fields(learn.add_argument_group("run parameters (docs/immune.md)"), LEARN_FIELDS)
    add_zenoh_fields(learn, ZENOH_FIELDS)
    learn.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.session import ZenohError
    from tartarus_py.experiments.robots.operator import NoOperator
    from tartarus_py.experiments.robots.outputs import write_learn_outputs
    from tartarus_py.experiments.robots.runs import plan_learn, run_learn_sweep
    from tartarus_py.experiments.rows import lag_warning
    from tartarus_py.scenarios.nxt_body import BrickError

    cfg = learn_from_mapping(config_values(args, LEARN_TABLE))
    plan_learn(cfg)  # every parameter checked before anything is written
    out = Path(cfg.out) if cfg.out else default_out("learn-")

    bar = progress(f"learn {cfg.params.scenario}", args.quiet)
    code, result = resumable(
        lambda: run_learn_sweep(cfg, out, bar),
        out / "runs.jsonl",
        out,
        (ZenohError, BrickError, NoOperator),
    )
    if code:
        return code
    rows, events = result
    warning = lag_warning(rows)
    hint = trace_hint(rows, out)
    rows = complete_only(rows, out)
    if not rows:
        print(f"results: {out}/runs.jsonl, events.jsonl")
        return 0
    figures: list[str] = []
    print(write_learn_outputs(rows, events, out, figures))
    if warning:
        print(f"tartarus: {warning}", file=sys.stderr)
    print(
        f"\nresults: {out}/  (config.toml, runs.jsonl, events.jsonl, summary.csv"
        + "".join(f", {f}.png" for f in figures)
        + (", each with its .svg and .csv)" if figures else ")")
    )
    if hint:
        print(hint)
    return 0
