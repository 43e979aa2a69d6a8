"""`tartarus replay DIR --run K`: a traced run as an animation (docs/traces.md, "Replay")."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tartarus_py.config import ConfigError

__all__ = ["add_parser", "traced_runs"]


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
    rep.add_argument(
        "--run", type=int, default=None, metavar="K",
        help="the run: its line in runs.jsonl, counted from 0 (omit to list the traced runs)",
    )  # fmt: skip
    rep.add_argument(
        "--out", metavar="FILE",
        help="FILE.mp4, FILE.gif or FILE.html (default: DIR/replay-K.mp4 with ffmpeg, "
        ".gif without)",
    )  # fmt: skip
    rep.add_argument("--robot", type=int, default=0, help="learning run: the robot shown")
    rep.add_argument("--frames", type=int, default=200, help="frames in the animation")
    rep.add_argument("--fps", type=int, default=12, help="frames per second of an MP4 or GIF")
    rep.set_defaults(func=run)


def traced_runs(out: Path) -> list[dict[str, Any]]:
    """Every row of a results folder's runs.jsonl, in order (whatever its experiment)."""
    from tartarus_py.analysis.store import read_runs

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
    from tartarus_py.analysis.tracefile import TraceError, read_trace

    out = Path(args.dir)
    rows = traced_runs(out)
    listing = "; ".join(_label(k, r) for k, r in enumerate(rows)) or "none"
    if args.run is None:
        print("runs (--run K):\n  " + "\n  ".join(_label(k, r) for k, r in enumerate(rows)))
        return 0
    if not 0 <= args.run < len(rows):
        raise ConfigError(f"--run {args.run}: {out} holds runs 0..{len(rows) - 1} ({listing})")
    row = rows[args.run]
    if not row.get("trace"):
        raise ConfigError(
            f"--run {args.run} has no trace: make its results with --trace ({listing})"
        )
    if args.frames < 2 or args.fps < 1:
        raise ConfigError("--frames must be at least 2 and --fps at least 1")
    target = Path(args.out) if args.out else out / f"replay-{args.run}{default_suffix()}"
    try:
        trace = read_trace(out / row["trace"])
        written = render(trace, target, robot=args.robot, frames=args.frames, fps=args.fps)
    except (TraceError, ReplayError) as exc:
        raise ConfigError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(f"cannot write {str(target)!r}: {exc.strerror or exc}") from None
    print(f"replay: {written}", file=sys.stdout)
    return 0
