"""`tartarus learn`: learning runs on either backend; their outputs (table, claims, figures)."""

from __future__ import annotations

import argparse
import csv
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

__all__ = ["add_parser", "write_learn_outputs"]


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


def write_learn_outputs(
    rows: list[dict[str, Any]],
    events: list[dict[str, Any]],
    out: Path,
    figures: list[str] | None = None,
) -> str:
    """Write summary.csv and the figures of a set of learning runs; return the text to print
    (the testing phase's table and the claims); `figures` gets the figures' names (an NXT
    body has no arena path, so no trajectory)."""
    from tartarus_py.analysis.immune import check_learning_claims, measures_table
    from tartarus_py.analysis.store import atomic

    table = measures_table(rows)
    with atomic(out / "summary.csv") as tmp, open(tmp, "w", newline="") as fh:
        csv.writer(fh).writerows(table)
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    text = ["Testing phase, means over runs (reward per step; shares of the test time):", *lines]
    claims = check_learning_claims(rows, events)
    if claims:
        text.append('\nClaims (docs/immune.md, "Claims"), over these runs:')
        text += ["  " + c.line() for c in claims]
    written = _figures(rows, events, out)
    if figures is not None:
        figures += written
    return "\n".join(text)


def _figures(rows: list[dict[str, Any]], events: list[dict[str, Any]], out: Path) -> list[str]:
    from tartarus_py.analysis.learn_plots import (
        evolution_figure,
        repertoire_figure,
        trajectory_figure,
    )
    from tartarus_py.scenarios.arena import ArenaConfig

    # Figures of the first run's first robot, the immune learner's if there is one.
    first = min(
        (r for r in rows if r["robots_detail"]),
        key=lambda r: (r["controller"] != "immune", r["run"]),
        default=None,
    )
    if first is None:
        return []
    ctrl, run = first["controller"], first["run"]
    robot = first["robots_detail"][0]
    rid = robot["robot"]
    evs = [e for e in events if e["controller"] == ctrl and e["run"] == run and e["robot"] == rid]
    name = f"{first['scenario'].upper()}, {ctrl}, run {run}, robot {rid}"
    evolution_figure(evs, out / "evolution", title=f"Evolution and selection ({name})")
    written = ["evolution"]
    if robot["repertoire"]:
        written.append("repertoire")
        repertoire_figure(
            robot["repertoire"],
            first["epsilon"],
            out / "repertoire",
            title=f"Repertoire in epitope space ({name}, ε = {first['epsilon']:g})",
        )
    if robot["test"] and all(c.get("path") for c in robot["test"].values()):  # in an arena
        trajectory_figure(
            robot["test"], ArenaConfig().size, out / "trajectory", title=f"Testing phase ({name})"
        )
        written.append("trajectory")
    return written
