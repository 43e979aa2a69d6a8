"""A zenoh run's nodes dying, leaving and coming back, as the controller books them
(docs/zenoh.md, "What happens in a run").

A node is dead when its process exits, when it falls silent (liveness.py) or when it says it
leaves (`Leave`: its node logic failed, a robot's brick stopped answering for good). A dead
node holds no solution and its iPkts are lost with it. A node from elsewhere (a join slot,
join.py) that is dead may claim its id again while the run is under way: when its readiness
comes, it lives again, starts at the run's clock, and the row says when it left and came back
(`rejoined`). Its first life's frames are in nobody's report, so such a row is never complete.

The node's side is here too: `leave`, when its own logic raises (it tells the controller and
ends with one line), and `start_late`, when its `go` comes after the run's first iteration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from typing import Any

from tartarus_py.backends.zenoh.control import Leave, Status
from tartarus_py.backends.zenoh.session import ZenohError
from tartarus_py.core.node import StartsLate

__all__ = ["GO_AGAIN_S", "Lives", "leave", "start_late"]

GO_AGAIN_S = 0.5  # a node back under way is sent go again this often until it has started


class Lives:
    """`dead` (node -> when it died, in iterations), why nodes left, and every return."""

    def __init__(self) -> None:
        self.dead: dict[int, float] = {}
        self.left: dict[int, str] = {}  # node -> the reason it gave when it last left
        self.rejoined: list[dict[str, Any]] = []  # {node, left_t, back_t, reason}, in order
        self.ipkts_lost = 0  # iPkts the dead held when they died
        self.going: dict[int, float] = {}  # node back under way -> when it was last sent go

    def died(self, node: int, now: float, state: dict[int, Status], events: list[Any]) -> bool:
        """Book `node` dead at `now` (False if it was already): its last status no longer
        holds a solution or iPkts (`state`), and a solved node's loss is an event."""
        if node in self.dead:
            return False
        self.dead[node] = now
        last = state.get(node)
        if last is not None:
            self.ipkts_lost += last.residents
            if last.solved:
                events.append((round(now, 6), node, False))
            state[node] = Status(
                node=node, t=now, solved=False, residents=0, done=True, quiesced=True
            )
        return True

    def leaves(
        self, node: int, reason: str, now: float, state: dict[int, Status], events: list[Any]
    ) -> None:
        """`node` says it leaves, and why (one line, bounded by its schema)."""
        self.left[node] = reason
        self.died(node, now, state, events)

    def heard(
        self, node: int, msg: Status, first: bool, slots: Any, alive: set[int], now: Any, at: float
    ) -> bool:
        """A valid status of `node` (`first`: its first), heard at monotonic `at`, `now` the
        run's clock (None before go), under the controller's lock. Books a readiness, and the
        return of a node into the place of one that died or left: only on a readiness (a
        status from before its go: not a former life's, late), and not once the run ends.
        True when go is to be sent to it (again: until its statuses show it started)."""
        ready = msg.t == 0 and msg.iterations == 0
        if first or (ready and node in slots.rejoining):
            alive.add(node)
            if slots.arrived(node) and node in self.dead and not slots.over:
                self.back(node, now)
                if now is not None:
                    self.going[node] = -GO_AGAIN_S
        if node not in self.going:
            return False
        if not ready:
            del self.going[node]  # it has started
            return False
        if at - self.going[node] < GO_AGAIN_S:
            return False
        self.going[node] = at
        return True

    def back(self, node: int, now: float | None) -> None:
        """`node`, dead, lives again from `now` (None: before go, when nothing was missed)."""
        left_t = self.dead.pop(node)
        if now is None:
            self.left.pop(node, None)
            return
        self.rejoined.append(
            {
                "node": node,
                "left_t": round(left_t, 3),
                "back_t": round(now, 3),
                "reason": self.left.pop(node, "silent"),
            }
        )

    def held(self, state: Mapping[int, Status]) -> dict[int, list[int]]:
        """The iPkt ids each live node held at its last status."""
        return {i: list(st.ipkts) for i, st in sorted(state.items()) if i not in self.dead}


def leave(driver: Any, exc: BaseException) -> ZenohError:
    """Node `driver` (a NodeDriver) leaves its run because its own logic raised `exc` (a
    robot's brick stopped answering after its retries): the controller is told why, at once,
    and the error to end the process with says how to come back."""
    text = str(exc).strip().splitlines()
    why = (text[0] if text else type(exc).__name__)[:200]
    run, me = driver.keys.run, driver.me
    try:
        driver.status_pub.put(driver.plane.seal("status", Leave(node=me, reason=why)))
    except Exception:  # noqa: BLE001 - no router now: the controller sees its silence
        pass
    again = ""
    if not driver.args.launched:
        again = f"; it may come back: the same command with --run {run} --id {me}"
    return ZenohError(f"{why}: node {me} left run {run}{again}")


def start_late(driver: Any, now: float) -> None:
    """Node `driver` got its `go` at iteration `now` of a run under way (it came back): it
    counts the iterations it missed as done, starts at once, numbers its frames above any its
    former life used (peers' replay windows remember those), and tells its node logic."""
    missed = min(math.floor(now), driver.plan.iterations)
    driver.clock.resume_at(now, missed)
    driver.interp.seq[driver.me] = time.time_ns() // 1000  # as Channels numbers control frames
    if isinstance(driver.node, StartsLate):
        driver.node.start_late(missed)
