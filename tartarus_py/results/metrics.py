"""Metrics of one run from its fraction-solved curve (docs/architecture.md, "Metrics"), and of
convergence through sharing from the nodes' lineage logs (docs/interpretations.md, "Lineage
and the no-sharing control")."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["convergence", "families_of", "lineage", "needed"]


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


Log = Sequence[Sequence[Any]]  # [[t, fingerprint or None, parent or None, 'own' | 'shared'], ...]


def families_of(logs: Mapping[int, Log]) -> dict[str, tuple[float, int]]:
    """Each solution's family: the (t, node) of the earliest 'own' record of it, or of its
    parent's family if it is an own mutant of a solution (a received one keeps its sender's)."""
    origin: dict[str, tuple[bool, float, int, str | None]] = {}  # fp -> (not own, t, node, parent)
    for node, log in logs.items():
        for t, fp, parent, via in log:
            if fp is None:
                continue
            mine = (via != "own", t, node, parent if via == "own" else None)
            if fp not in origin or mine[:3] < origin[fp][:3]:
                origin[fp] = mine
    family: dict[str, tuple[float, int]] = {}
    for start in origin:
        chain: dict[str, None] = {}  # in order, and found in O(1)
        fp = start
        while fp not in family:
            _, t, node, parent = origin[fp]
            chain[fp] = None
            if parent is None or parent not in origin or parent in chain:
                family[fp] = (t, node)  # founds a family (or a parent nobody logged)
                break
            fp = parent
        root = family[fp]
        for f in chain:
            family[f] = root
    return family


def lineage(
    logs: Mapping[int, Log], n: int, share: float = 0.9, t_first: float | None = None
) -> dict[str, Any]:
    """Convergence to one family of solutions: t90_lineage (the first time ≥ `share` of the N
    nodes hold solutions of one family), η_lineage = t90_lineage − t_first (censored: None),
    families held at the end, the largest one's size, and nodes first solved by a received one.

    `logs`: node -> its lineage log (agents/social.py, `Lineage`); a node missing from it holds
    nothing. `t_first` defaults to the logs' first solution.
    """
    family = families_of(logs)
    need = needed(n, share)
    events: dict[float, list[tuple[int, str | None]]] = defaultdict(list)
    solved_by_sharing = 0
    for node, log in logs.items():
        first = next((rec for rec in log if rec[1] is not None), None)
        solved_by_sharing += first is not None and first[3] == "shared"
        for t, fp, _, _ in log:
            events[t].append((node, fp))
    if t_first is None:
        t_first = min((t for t, evs in events.items() if any(fp for _, fp in evs)), default=None)
    held: dict[int, tuple[float, int]] = {}
    counts: Counter[tuple[float, int]] = Counter()
    t90 = None
    for t in sorted(events):
        touched = set()
        for node, fp in events[t]:  # a node's records at one time stay in its log's order
            old = held.pop(node, None)
            if old is not None:
                counts[old] -= 1
            if fp is not None:
                held[node] = family[fp]
                counts[family[fp]] += 1
                touched.add(family[fp])
        if t90 is None and any(counts[f] >= need for f in touched):
            t90 = t
    censored = t90 is None or t_first is None
    return {
        "t90_lineage": t90,
        "eta_lineage": None if censored else round(t90 - t_first, 6),
        "censored_lineage": censored,
        "families": len(set(held.values())),
        "largest_family": max(counts.values(), default=0),
        "solved_by_sharing": int(solved_by_sharing),
    }
