"""`tartarus emulate`: the sharing sweep; its outputs (summary, claims, figure)."""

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
    EMULATE_TABLE,
    RUN_FIELDS,
    SWEEP_FIELDS,
    ZENOH_FIELDS,
    sweep_from_mapping,
)

__all__ = ["add_parser", "format_summary", "write_outputs"]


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
    from tartarus_py.analysis.stats import check_claims
    from tartarus_py.backends.zenoh.session import ZenohError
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
        for c in claims:
            print("  " + c.line())
    files = "config.toml, runs.jsonl, summary.csv, figure.png, figure.svg, figure.csv"
    print(f"\nresults: {out}/  ({files})")
    if hint:
        print(hint)
    return 0


def write_outputs(rows: list[dict[str, Any]], out: Path) -> list[dict[str, Any]]:
    """summary.csv and the figure of a sweep's rows; returns the summary."""
    from tartarus_py.analysis.plots import draw_figure
    from tartarus_py.analysis.stats import summarize
    from tartarus_py.analysis.store import atomic

    summary = summarize(rows)
    with atomic(out / "summary.csv") as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(summary[0]))
        writer.writeheader()
        writer.writerows(summary)
    counting = " and ".join(dict.fromkeys(r.get("counting", "unicast") for r in rows))
    draw_figure(
        rows,
        out / "figure",
        title=f"Broadcast vs Intelligent Packet Migration "
        f"({counting} counting, until {rows[0].get('until', 'converged')})",
    )
    return summary


def _pm(mean: float | None, sd: float | None, digits: int = 1) -> str:
    if mean is None:
        return "—"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def format_summary(summary: list[dict[str, Any]]) -> str:
    """The summary table `tartarus emulate` prints."""
    head = (
        "N",
        "scheme",
        "iPkts",
        "runs",
        "γ_avg ± sd",
        "η ± sd",
        "censored",
        "t_first",
        "kB/node",
        "mJ/node",
    )
    lines = [head]
    for s in summary:
        lines.append(
            (
                str(s["nodes"]),
                s["label"],
                str(s["ipkts"]),
                str(s["runs"]),
                _pm(s["gamma_mean"], s["gamma_sd"]),
                _pm(s["eta_mean"], s["eta_sd"]),
                f"{s['censored']}/{s['runs']}",
                "—" if s["t_first_mean"] is None else f"{s['t_first_mean']:.1f}",
                f"{s['bytes_per_node'] / 1000:.1f}",
                f"{s['energy_j_per_node'] * 1000:.2f}",
            )
        )
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    text = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text)
