"""The live dashboard's state: what `tartarus watch` shows of the runs it hears (sans-I/O).

`Dashboard.feed(snapshot, at)` takes a controller's snapshot (a plain dict of
backends/zenoh/watch.py's `Snapshot`) and the wall time it came; it keeps, per run, the
fraction-solved curve and the messages per second between snapshots. `state()` is what the
page draws (analysis/page.py): the run heard last, or the one asked for.
"""

from __future__ import annotations

from typing import Any

from tartarus_py.analysis.scenes import circle

__all__ = ["Dashboard"]

_KEEP = 4000  # points of each curve kept (at 4 snapshots a second, over 16 minutes)
_RUNS = 8  # runs remembered (the oldest heard is forgotten first)
_SILENT_S = 5.0  # the run shown is left for another once it is done or this long silent


class _Run:
    def __init__(self, snap: dict[str, Any]) -> None:
        self.pos = circle(snap["nodes"])
        self.curve: list[list[float]] = []
        self.rates: list[list[float]] = []
        self.last: dict[str, Any] = snap
        self.last_at: float | None = None
        self.hops: dict[int, int] = {}  # iPkt -> host at the last snapshot
        self.fly: list[list[int]] = []  # [iPkt, from, to] of the moves since the last one
        self.moving: set[int] = set()  # iPkts in no status now: shown at their last host


class Dashboard:
    """The runs heard so far and what to show of them; `run`: follow only this run id."""

    def __init__(self, run: str = "") -> None:
        self.only = run
        self.runs: dict[str, _Run] = {}
        self.current = ""
        self.updates = 0  # snapshots taken in
        self.rejected = 0  # snapshots refused (malformed: counted by the caller too)

    def feed(self, snap: dict[str, Any], at: float) -> bool:
        """Take in a snapshot; False (and nothing changes) if it does not fit its run (its
        node count changed: not the run's controller speaking)."""
        run_id = snap["run"]
        if self.only and run_id != self.only:
            return True
        r = self.runs.get(run_id)
        if r is None:
            r = self.runs[run_id] = _Run(snap)
            while len(self.runs) > _RUNS:
                del self.runs[next(iter(self.runs))]
        elif snap["nodes"] != r.last["nodes"]:
            return False
        prev, prev_at = r.last, r.last_at
        t, n = snap["t"], snap["nodes"]
        r.curve.append([t, len(snap["solved"]) / n])
        if prev_at is not None and at > prev_at:
            rate = max(0, snap["sends"] - prev["sends"]) / (at - prev_at)
            r.rates.append([t, round(rate, 1)])
        del r.curve[:-_KEEP], r.rates[:-_KEEP]
        seen = dict(snap["ipkts"])
        r.fly = [[p, r.hops[p], host] for p, host in seen.items() if r.hops.get(p, host) != host]
        # An iPkt between two hosts is in no node's status for a moment (its sender has let
        # it go, its receiver takes it at its next iteration): it is shown where it was last,
        # unless that node died (and the iPkt with it).
        dead = set(snap["dead"])
        r.moving = {p for p, host in r.hops.items() if p not in seen and host not in dead}
        r.hops = {**{p: r.hops[p] for p in r.moving}, **seen}
        r.last, r.last_at = snap, at
        # Two runs on one router: the page stays on the one it shows until it is done or
        # falls silent, then takes the one heard now.
        shown = self.runs.get(self.current)
        if (
            shown is None
            or shown is r
            or shown.last["phase"] == "done"
            or (shown.last_at is not None and at - shown.last_at > _SILENT_S)
        ):
            self.current = run_id
        self.updates += 1
        return True

    def state(self) -> dict[str, Any]:
        """What the page shows now (`run` empty: nothing heard yet)."""
        if not self.current:
            note = f"waiting for run {self.only}" if self.only else "waiting for a run"
            return {"run": "", "note": note, "updates": self.updates}
        r = self.runs[self.current]
        s = r.last
        n = s["nodes"]
        edges = [[i, j] for i, nbrs in enumerate(s["adj"]) for j in nbrs if i < j]
        solved = set(s["solved"])
        return {
            "run": s["run"],
            "runs": list(self.runs),
            "title": f"{s['label']} · {n} nodes",
            "phase": s["phase"],
            "cap": s["cap"],
            "progress": min(1.0, s["t"] / s["cap"]) if s["cap"] else 0.0,
            "solved": len(solved),
            "rate": r.rates[-1][1] if r.rates else 0.0,
            "dead": s["dead"],
            "hung": s["hung"],
            "alive": len(s["alive"]),
            "updates": self.updates,
            "scene": {
                "nodes": n,
                "pos": r.pos,
                "epochs": [edges],
                "ipkts": sorted(r.hops),
            },
            "frame": {
                "t": s["t"],
                "e": 0,
                "epoch": s["epoch"],
                "solved": "".join("1" if i in solved else "0" for i in range(n)),
                "at": {str(p): host for p, host in r.hops.items()},
                "moving": sorted(r.moving),
                "fly": r.fly,
                "bcast": [],
            },
            "curve": list(r.curve),
            "rates": list(r.rates),
        }
