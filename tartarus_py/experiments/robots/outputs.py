"""What a set of learning runs writes beside its rows and prints (`tartarus learn`, `plot`
and the API's `figures=True`): summary.csv, the figures of its first robot, the testing
phase's table and the claims."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

__all__ = ["write_learn_outputs"]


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
    from tartarus_py.results.store import atomic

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
