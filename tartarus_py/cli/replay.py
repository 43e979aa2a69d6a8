"""`tartarus replay DIR --run K`: a traced run as an animation (docs/traces.md, "Replay")."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import add_fields, config_values
from tartarus_py.config import ConfigError
from tartarus_py.config.commands import ReplayConfig, from_values

__all__ = ["add_parser", "traced_runs"]

_TABLE = {f.name: f for f in dataclasses.fields(ReplayConfig)}


def add_parser(sub: Any) -> None:
    rep = sub.add_parser(
        "replay",
        help="animate a traced run (tartarus emulate|learn --trace)",
        description="Render run K of a results folder written with --trace: the graph with "
        "its changing edges, iPkts moving, nodes shaded by solved state and the solved "
        "curve (a learning run: one robot's arena). MP4 where ffmpeg is installed, GIF "
        "otherwise, or a self-contained HTML page with a slider (--out FILE.html).",
    )
    rep.add_argument("dir", metavar="DIR", help="a results folder written with --trace")
    add_fields(rep, dataclasses.fields(ReplayConfig))
    rep.set_defaults(func=run)


def traced_runs(out: Path) -> list[dict[str, Any]]:
    """Every row of a results folder's runs.jsonl, in order (whatever its experiment)."""
    from tartarus_py.results.store import read_runs

    runs = out / "runs.jsonl"
    if not runs.is_file():
        raise ConfigError(f"{str(runs)!r} does not exist: DIR must be a results folder")
    return read_runs(runs, required=())


def _label(k: int, row: dict[str, Any]) -> str:
    if "scheme" in row:
        what = f"N={row['nodes']} {row['scheme']}" + (
            f" {row['ipkts']} iPkts" if row["scheme"] == "ipkt" else ""
        )
    else:
        what = f"{row.get('scenario', '?')} {row.get('controller', '?')}"
    return f"{k}: {what}, run {row.get('run')}" + ("" if row.get("trace") else " (no trace)")


def run(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.scenes import ReplayError, default_suffix, render
    from tartarus_py.results.tracefile import TraceError, read_trace

    cfg = from_values(ReplayConfig, config_values(args, _TABLE))
    out = Path(args.dir)
    rows = traced_runs(out)
    listing = "; ".join(_label(k, r) for k, r in enumerate(rows)) or "none"
    if cfg.run is None:
        print("runs (--run K):\n  " + "\n  ".join(_label(k, r) for k, r in enumerate(rows)))
        return 0
    if not 0 <= cfg.run < len(rows):
        raise ConfigError(f"--run {cfg.run}: {out} holds runs 0..{len(rows) - 1} ({listing})")
    row = rows[cfg.run]
    if not row.get("trace"):
        raise ConfigError(
            f"--run {cfg.run} has no trace: make its results with --trace ({listing})"
        )
    target = Path(cfg.out) if cfg.out else out / f"replay-{cfg.run}{default_suffix()}"
    try:
        trace = read_trace(out / row["trace"])
        written = render(trace, target, robot=cfg.robot, frames=cfg.frames, fps=cfg.fps)
    except (TraceError, ReplayError) as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    print(f"replay: {written}", file=sys.stdout)
    return 0
