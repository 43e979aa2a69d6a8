"""Metrics of one run from its fraction-solved curve (docs/architecture.md, "Metrics")."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["convergence", "needed"]


def needed(n: int, share: float = 0.9) -> int:
    """Nodes that must hold a solution for t90: ceil(share·N), at least 1."""
    return max(1, math.ceil(share * n - 1e-9))


def convergence(curve: Sequence[Sequence[float]], n: int, share: float = 0.9) -> dict:
    """t_first, t90, η = t90 − t_first, and whether the run is censored.

    `curve` is [[t, solved_count], ...] in time order, one point per change. A run that never
    reaches `share` is censored: t90 and η are None, never a number.
    """
    need = needed(n, share)
    t_first = t90 = None
    for t, count in curve:
        if t_first is None and count > 0:
            t_first = t
        if count >= need:
            t90 = t
            break
    censored = t90 is None
    eta = None if censored else round(t90 - t_first, 6)
    return {"t_first": t_first, "t90": t90, "eta": eta, "censored": censored}
