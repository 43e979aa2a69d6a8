"""`tartarus plot DIR`: redraw a results folder's figures (and summary) from its files."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any

from tartarus_py.cli.common import add_fields, config_values
from tartarus_py.config import ConfigError
from tartarus_py.config.commands import PlotConfig, from_values

__all__ = ["add_parser"]


_FORMATS = ("png", "svg", "pdf")
_OWN = ("summary", "runs", "config", "events", "figure")  # results files of a folder
_TABLE = {f.name: f for f in dataclasses.fields(PlotConfig)}


def add_parser(sub: Any) -> None:
    plot = sub.add_parser(
        "plot",
        help="redraw the figures of a results folder from its files, or draw one of your choice",
        description="Redraw a results folder's figures (and summary) from its files. For an "
        "emulation sweep, --kind scaling draws each --metric against N instead, a line per "
        "scheme (or per --by variant) with 95 %% confidence intervals; --out writes one "
        "figure where you say, in the format its suffix names.",
    )
    plot.add_argument(
        "dir", metavar="DIR", help="a results folder of `tartarus emulate` or `tartarus learn`"
    )
    add_fields(plot, dataclasses.fields(PlotConfig))
    plot.set_defaults(func=run)


def _choices(args: argparse.Namespace) -> tuple[str, tuple[str, ...], str, Path | None]:
    """(--kind, --metric, --by, --out) checked, each refused in one line naming the flag."""
    from tartarus_py.analysis.scaling import METRICS, VARIANTS

    cfg = from_values(PlotConfig, config_values(args, _TABLE))
    if cfg.kind == "bars" and (cfg.metric or cfg.by):
        raise ConfigError("--metric and --by are for --kind scaling")
    metrics = tuple(m.strip() for m in (cfg.metric or "gamma,eta").split(","))
    for m in metrics:
        if m not in METRICS:
            raise ConfigError(f"--metric: unknown value {m!r} (choose from {', '.join(METRICS)})")
    by = cfg.by or "scheme"
    if by not in VARIANTS:
        raise ConfigError(f"--by: unknown value {by!r} (choose from {', '.join(VARIANTS)})")
    out = Path(cfg.out) if cfg.out else None
    if out is not None and out.suffix[1:] not in _FORMATS:
        raise ConfigError(f"--out {cfg.out!r}: name a .png, .svg or .pdf file")
    # Its .csv goes beside it: never over a results file of DIR.
    if out is not None and out.stem in _OWN and out.resolve().parent == Path(args.dir).resolve():
        raise ConfigError(f"--out {cfg.out!r} would replace {out.stem}.csv of {args.dir!r}")
    return cfg.kind, metrics, by, out


def _specs(folder: Path, rows: list[dict[str, Any]]) -> dict[str, dict[int, int]] | None:
    """Each --ipkts spec of the sweep's config.toml -> its iPkt count at each size."""
    from tartarus_py.config import EMULATE_TABLE, convert, load_toml, resolve_ipkts

    # Only --ipkts is read: the rest of the file (a policy registered in the sweep's own
    # process, a plugin gone since) need not be valid here. Without it, a line per count.
    try:
        raw = load_toml(folder / "config.toml").get("ipkts")
        specs = convert("ipkts", raw, EMULATE_TABLE) if raw is not None else ()
        sizes = sorted({r["nodes"] for r in rows})
        return {s: {n: resolve_ipkts((s,), n)[0] for n in sizes} for s in specs} or None
    except ConfigError:
        return None


def run(args: argparse.Namespace) -> int:
    from tartarus_py.cli.common import complete_only
    from tartarus_py.results.store import LEARN_REQUIRED, read_runs

    kind, metrics, by, target = _choices(args)  # the flags first: no folder is read for them
    out = Path(args.dir)
    runs = out / "runs.jsonl"
    if not runs.is_file():
        raise ConfigError(f"{str(runs)!r} does not exist")
    learning = (out / "events.jsonl").is_file()
    if learning and (target is not None or kind != "bars"):
        raise ConfigError("--kind, --metric, --by and --out are for an emulation folder")
    try:
        if learning:  # a `tartarus learn` folder
            from tartarus_py.experiments.robots.outputs import write_learn_outputs
            from tartarus_py.experiments.robots.runs import read_events

            rows = complete_only(read_runs(runs, LEARN_REQUIRED), out)
            if not rows:
                raise ConfigError(f"{str(runs)!r} holds no complete run")
            figures: list[str] = []
            write_learn_outputs(rows, read_events(out / "events.jsonl"), out, figures)
            print(f"figures: {out}/" + ", ".join(f"{f}.png" for f in figures))
            return 0
        from tartarus_py.experiments.orgate.outputs import write_outputs

        rows = complete_only(read_runs(runs), out)
        if not rows:
            raise ConfigError(f"{str(runs)!r} holds no complete run")
        if kind == "scaling":
            from tartarus_py.analysis.scaling import draw_scaling

            dest = target or out / "scaling.png"
            draw_scaling(rows, dest, metrics, _specs(out, rows), by)
            print(f"figure: {dest} (and {dest.with_suffix('.csv')})")
            return 0
        if target is not None:
            from tartarus_py.analysis.plots import draw_figure

            draw_figure(rows, target, formats=(target.suffix[1:],))
            print(f"figure: {target} (and {target.with_suffix('.csv')})")
            return 0
        write_outputs(rows, out)
    except OSError as exc:
        where = target or out
        raise ConfigError(f"cannot write {str(where)!r}: {exc.strerror}") from None
    print(f"figure: {out / 'figure.png'}, {out / 'figure.svg'}")
    return 0
