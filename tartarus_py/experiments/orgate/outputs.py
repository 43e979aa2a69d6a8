"""What a sweep of OR-gate runs writes beside its rows and prints (`tartarus emulate`, `plot`,
`merge` and the API's `figures=True`): summary.csv, the figure, and the summary table."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

__all__ = ["format_summary", "write_outputs"]


def write_outputs(rows: list[dict[str, Any]], out: Path) -> list[dict[str, Any]]:
    """summary.csv and the figure of a sweep's rows; returns the summary."""
    from tartarus_py.analysis.plots import draw_figure
    from tartarus_py.analysis.stats import summarize
    from tartarus_py.results.store import atomic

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
