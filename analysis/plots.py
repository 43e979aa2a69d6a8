"""The sharing figure in the paper's layout: per N a group of b-cast, (no sharing, if the sweep
ran the control,) iPkt-x1, iPkt-x2, …; γ_avg bars on the left axis and η bars on the right
axis, error bars = sd over runs, and the number of censored runs (η unknown) over their bar.
More than four sizes wrap into rows of four."""

from __future__ import annotations

from pathlib import Path
from typing import Any

# matplotlib's object API (Figure, not pyplot): drawing here never selects or switches the
# backend of the program that imports us (a notebook keeps its own).
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from tartarus_py.analysis.stats import summarize
from tartarus_py.analysis.style import PALETTE, styled
from tartarus_py.results.store import save_data, save_figures

__all__ = ["draw_figure"]

_GAMMA, _ETA = PALETTE[0], PALETTE[1]  # η's bars are hatched too: grayscale tells them apart


_PER_ROW = 4  # sizes per row of the bar figure


def _bars(ax: Any, ax2: Any, summary: list[dict[str, Any]]) -> float:
    """One row of the figure: the bar pairs of these sizes, γ_avg on `ax`, η on `ax2`;
    returns where its last pair stands."""
    width, gap = 0.38, 0.9
    x = 0.0
    ticks, ticklabels, group_mid = [], [], {}
    for n in sorted({s["nodes"] for s in summary}):
        cells = [s for s in summary if s["nodes"] == n]
        start = x
        for s in cells:
            ax.bar(
                x - width / 2,
                s["gamma_mean"],
                width,
                yerr=s["gamma_sd"],
                color=_GAMMA,
                capsize=3,
                edgecolor="black",
                linewidth=0.5,
            )
            if s["eta_mean"] is not None:
                ax2.bar(
                    x + width / 2,
                    s["eta_mean"],
                    width,
                    yerr=s["eta_sd"],
                    color=_ETA,
                    hatch="//",
                    capsize=3,
                    edgecolor="black",
                    linewidth=0.5,
                )
            if s["censored"]:
                y = (s["eta_mean"] or 0) + (s["eta_sd"] or 0)
                ax2.annotate(
                    f"{s['censored']}/{s['runs']}\ncensored",
                    (x + width / 2, y),
                    xytext=(0, 4),
                    textcoords="offset points",
                    ha="center",
                    va="bottom",
                    fontsize=7,
                    color="firebrick",
                )
            ticks.append(x)
            ticklabels.append(s["label"])
            x += 1.0
        group_mid[n] = (start + x - 1.0) / 2
        x += gap
    ax.set_xticks(ticks, ticklabels, rotation=30, ha="right", fontsize=8)
    for n, mid in group_mid.items():
        ax.annotate(
            f"N = {n}",
            (mid, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(0, 4),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontweight="bold",
        )
    ax.set_ylabel(r"$\gamma_{avg}$: communications per node (sends + receives)")
    ax2.set_ylabel(r"$\eta$: convergence count (iterations, $t_{90} - t_{first}$)")
    ax.set_ylim(bottom=0)
    ax2.set_ylim(bottom=0, top=ax2.get_ylim()[1] * 1.15)
    return x - gap - 1.0


@styled
def draw_figure(
    rows: list[dict[str, Any]],
    out_stem: str | Path,
    title: str = "",
    formats: tuple[str, ...] = ("png", "svg"),
) -> list[Path]:
    """Draw the figure from runs.jsonl rows; write out_stem.png and out_stem.svg (or the
    `formats` given), and what they draw in out_stem.csv (one line per bar pair)."""
    summary = summarize(rows)
    sizes = sorted({s["nodes"] for s in summary})
    # Many sizes wrap into rows of at most _PER_ROW groups, so the figure stays readable.
    chunks = [sizes[i : i + _PER_ROW] for i in range(0, len(sizes), _PER_ROW)] or [[]]
    widest = max(sum(1 for s in summary if s["nodes"] in c) for c in chunks)
    fig = Figure(
        figsize=(max(6.0, 1.1 * widest + 1.5), 4.2 * len(chunks) + 0.6), layout="constrained"
    )
    axes = fig.subplots(len(chunks), 1, squeeze=False)[:, 0]
    twins = [ax.twinx() for ax in axes]
    ends = [
        _bars(ax, ax2, [s for s in summary if s["nodes"] in chunk])
        for ax, ax2, chunk in zip(axes, twins, chunks, strict=True)
    ]
    # Every row on the same scales, so bars compare across rows and a short last row is not
    # stretched.
    tops = max(ax.get_ylim()[1] for ax in axes), max(ax2.get_ylim()[1] for ax2 in twins)
    for ax, ax2 in zip(axes, twins, strict=True):
        ax.set_xlim(-0.6, max(ends) + 0.6)
        ax.set_ylim(0, tops[0])
        ax2.set_ylim(0, tops[1])
    runs = max((s["runs"] for s in summary), default=0)
    fig.legend(
        handles=[
            Patch(color=_GAMMA, label=r"$\gamma_{avg}$ (left axis)"),
            Patch(facecolor=_ETA, hatch="//", edgecolor="black", label=r"$\eta$ (right axis)"),
        ],
        loc="outside lower center",
        ncols=2,
        fontsize=8,
        title=f"mean ± sd over {runs} runs; censored runs (no η) counted over their bar",
        title_fontsize=8,
    )
    fig.suptitle(title or "Broadcast vs Intelligent Packet Migration", fontsize=11)
    out_stem = Path(out_stem)
    paths = [out_stem.with_suffix(f".{f}") for f in formats]
    save_figures(fig, paths)
    keys = ("nodes", "label", "runs", "gamma_mean", "gamma_sd", "eta_mean", "eta_sd", "censored")
    save_data([{k: s.get(k) for k in keys} for s in summary], out_stem.with_suffix(".csv"))
    return paths
