"""`tartarus plot DIR`: redraw a results folder's figures (and summary) from its files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from tartarus_py.config import ConfigError

__all__ = ["add_parser"]


def add_parser(sub: Any) -> None:
    plot = sub.add_parser("plot", help="redraw the figures of a results folder from its files")
    plot.add_argument(
        "dir", metavar="DIR", help="a results folder of `tartarus emulate` or `tartarus learn`"
    )
    plot.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.store import LEARN_REQUIRED, read_runs
    from tartarus_py.cli.common import complete_only

    out = Path(args.dir)
    runs = out / "runs.jsonl"
    if not runs.is_file():
        raise ConfigError(f"{str(runs)!r} does not exist")
    try:
        if (out / "events.jsonl").is_file():  # a `tartarus learn` folder
            from tartarus_py.cli.learn import write_learn_outputs
            from tartarus_py.experiments.robots.runs import read_events

            rows = complete_only(read_runs(runs, LEARN_REQUIRED), out)
            if not rows:
                raise ConfigError(f"{str(runs)!r} holds no complete run")
            figures: list[str] = []
            write_learn_outputs(rows, read_events(out / "events.jsonl"), out, figures)
            print(f"figures: {out}/" + ", ".join(f"{f}.png" for f in figures))
            return 0
        from tartarus_py.cli.emulate import write_outputs

        rows = complete_only(read_runs(runs), out)
        if not rows:
            raise ConfigError(f"{str(runs)!r} holds no complete run")
        write_outputs(rows, out)
    except OSError as exc:
        raise ConfigError(f"cannot write into {str(out)!r}: {exc.strerror}") from None
    print(f"figure: {out / 'figure.png'}, {out / 'figure.svg'}")
    return 0
