"""The scaling figure: a metric against N, one line per scheme (or variant), the mean over runs
with its 95 % confidence interval (docs/results.md, "Figures"). It answers what the bar
figure cannot once a sweep has many sizes: how γ_avg, η, bytes or energy grow with the swarm.

An iPkt line follows the sweep's `--ipkts` spec ("10%": 2 iPkts at N = 20, 4 at N = 40), not
a fixed count, when `specs` gives each spec's count at each size; otherwise each count is its
own line.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from statistics import fmean, stdev
from typing import Any

from matplotlib.figure import Figure

from tartarus_py.analysis.stats import label
from tartarus_py.analysis.style import LINES, series, styled
from tartarus_py.results.store import save_data, save_figure
from tartarus_py.results.variants import AXES, variant

__all__ = ["METRICS", "VARIANTS", "draw_scaling"]

# metric -> (its row field, per node?, its axis label); η over uncensored runs only.
METRICS: dict[str, tuple[str, bool, str]] = {
    "gamma": ("gamma", False, r"$\gamma_{avg}$: communications per node"),
    "eta": ("eta", False, r"$\eta$: convergence count (iterations)"),
    "bytes": ("bytes", True, "bytes sent per node"),
    "energy": ("energy_j", True, "radio energy per node (J)"),
}
VARIANTS = ("scheme", *AXES)  # what --by may split lines by


def _ci95(values: list[float]) -> float:
    """Half the width of the 95 % t-interval of the mean (0 for fewer than 2 values)."""
    if len(values) < 2:
        return 0.0
    from scipy.stats import t

    return float(t.ppf(0.975, len(values) - 1) * stdev(values) / math.sqrt(len(values)))


Specs = dict[str, dict[int, int]]  # an --ipkts spec ("10%") -> {N: its iPkt count at N}


def _line(row: dict[str, Any], specs: Specs | None, axes: list[str]) -> list[str]:
    """The lines a row is a point of (two specs may give the same count at a size), named
    with its values of `axes` (a policy only on iPkt lines: b-cast moves none)."""
    if row["scheme"] != "ipkt":
        names = [label(row["scheme"], row["ipkts"])]
    elif specs:
        n, x = row["nodes"], row["ipkts"]
        names = [f"iPkt {s}" for s, counts in specs.items() if counts.get(n) == x]
    else:
        names = [label("ipkt", row["ipkts"])]
    values = [
        str(row[a]) if a in row else f"no {a}"  # a row from before the field existed
        for a in axes
        if a != "policy" or row["scheme"] == "ipkt"
    ]
    return [", ".join((n, *values)) for n in names]


def line_axes(rows: list[dict[str, Any]], by: str = "scheme") -> list[str]:
    """The axes that name lines: every one the rows vary in (a sweep's variants: lines of
    different policies are never pooled), and `by`."""
    varied = {a for a in AXES if len({variant(r)[AXES.index(a)] for r in rows} - {""}) > 1}
    return [a for a in AXES if a in varied or a == by]


def points(
    rows: list[dict[str, Any]], metric: str, specs: Specs | None = None, by: str = "scheme"
) -> list[dict[str, Any]]:
    """One point per (line, N): the metric's mean over the runs, its 95 % CI, how many runs."""
    field, per_node, _ = METRICS[metric]
    axes = line_axes(rows, by)
    cells: dict[tuple[str, int], list[float]] = defaultdict(list)
    for r in rows:
        if metric == "eta" and r["censored"]:
            continue
        v = r[field]
        if v is None:
            continue
        for name in _line(r, specs, axes):
            cells[(name, r["nodes"])].append(v / r["nodes"] if per_node else v)
    return [
        {"line": name, "nodes": n, "metric": metric, "mean": fmean(vs), "ci95": _ci95(vs),
         "runs": len(vs)}
        for (name, n), vs in sorted(cells.items(), key=lambda kv: (kv[0][0], kv[0][1]))
    ]  # fmt: skip


@styled
def draw_scaling(
    rows: list[dict[str, Any]],
    out: str | Path,
    metrics: tuple[str, ...] = ("gamma", "eta"),
    specs: Specs | None = None,
    by: str = "scheme",
    title: str = "",
) -> list[Path]:
    """A panel per metric, the metric against N; written to `out` (its suffix: png, svg or
    pdf) and what it draws to `out` with .csv."""
    pts = {m: points(rows, m, specs, by) for m in metrics}
    sizes = sorted({r["nodes"] for r in rows})
    fig = Figure(figsize=(4.2 * len(metrics) + 0.6, 3.8), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    order = ["b-cast", "no sharing", *(f"iPkt {x}" for x in specs or ())]

    def rank(name: str) -> tuple[int, str]:  # b-cast, no sharing, the specs as given, counts
        head = name.split(", ")[0]
        if head in order:
            return order.index(head), name
        return len(order) + int(head.split("-")[-1]) if head.startswith("iPkt-") else 999, name

    names = sorted({p["line"] for ps in pts.values() for p in ps}, key=rank)
    for ax, m in zip(axes, metrics, strict=True):
        for i, name in enumerate(names):
            mine = [p for p in pts[m] if p["line"] == name]
            if not mine:
                continue
            colour, marker = series(i)
            ax.errorbar(
                [p["nodes"] for p in mine],
                [p["mean"] for p in mine],
                yerr=[p["ci95"] for p in mine],
                color=colour,
                marker=marker,
                linestyle=LINES[i % len(LINES)],
                capsize=3,
                label=name,
            )
        if sizes and sizes[-1] >= 8 * sizes[0]:
            ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.set_xlabel("N (nodes)")
        ax.set_ylabel(METRICS[m][2])
        ax.set_ylim(bottom=0)
    runs = max((p["runs"] for ps in pts.values() for p in ps), default=0)
    # Every line once, whichever panel has it (a line with no η is in the γ panel only).
    keyed: dict[str, Any] = {}
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            keyed.setdefault(text, handle)
    fig.legend(
        [keyed[n] for n in names if n in keyed],
        [n for n in names if n in keyed],
        loc="outside lower center",
        ncols=min(4, max(1, len(names))),
        title=f"mean and 95 % CI over up to {runs} runs"
        + ("; η over uncensored runs" if "eta" in metrics else ""),
        title_fontsize=8,
    )
    fig.suptitle(title or "Scaling: broadcast vs Intelligent Packet Migration", fontsize=11)
    out = Path(out)
    save_figure(fig, out, dpi=150 if out.suffix == ".png" else None)
    save_data([p for m in metrics for p in pts[m]], out.with_suffix(".csv"))
    return [out, out.with_suffix(".csv")]
