"""Which variant of a sweep a row belongs to: the values of the run parameters a sweep may
take several of. Sweeps resume, studies key and merges match runs by it, and the summary,
figures and claims split by it (docs/results.md, "Variants")."""

from __future__ import annotations

from typing import Any

__all__ = ["AXES", "variant"]

AXES = ("counting", "policy", "task", "learner")
"""Run parameters a sweep may take several values of (config's AXES, in its order): a cell of
the summary, the figure and the claims is one value of each."""


def variant(row: dict[str, Any]) -> tuple[str, ...]:
    """The axes' values a row's run depends on: b-cast and the control move no iPkt, so their
    policy is ''."""
    return tuple(
        "" if a == "policy" and row["scheme"] != "ipkt" else str(row.get(a, "")) for a in AXES
    )
