"""The clocks of a run, sans I/O (docs/architecture.md, "Time"), in iterations of its run's
clock. `IterationClock`: when a node's iterations and timers fall; both backends drive it, the
sim backend as simpy timeouts, a zenoh node against its wall clock, so the schedule is one
piece of code. `RunClock`: the run's own time, its topology epochs and its cap, which a zenoh
controller, its nodes and its record read."""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any

__all__ = ["IterationClock", "RunClock"]


class IterationClock:
    """A start phase in [0, 1) drawn from the node's timing stream, then `cap` iterations of
    1 ± `jitter` each, drawn from the same stream one by one, and the timers its logic sets.
    The draws come in the same order on either backend: the same run seed gives the same
    schedule."""

    def __init__(self, rng: Any, jitter: float, cap: int) -> None:
        self._rng, self.jitter, self.cap = rng, jitter, cap
        self.phase = float(rng.random())
        self.next_at = self.phase  # when the next event of the schedule falls
        self.started = False
        self.iterations = 0  # iterations done (a node back in a run under way: as if done)
        self._timers: list[tuple[float, int, Any]] = []
        self._seq = 0

    def interval(self) -> float:
        """The next iteration's length: 1 ± jitter, uniform."""
        j = self.jitter
        return 1.0 + j * (2.0 * self._rng.random() - 1.0) if j else 1.0

    @property
    def finished(self) -> bool:
        return self.iterations >= self.cap

    def tick(self) -> str:
        """The schedule's event at `next_at`, now taken: 'start', 'iterate', or 'last' (the
        cap's iteration: the node is done after it); the next one is scheduled."""
        if not self.started:
            self.started, what = True, "start"
        else:
            self.iterations += 1
            what = "last" if self.iterations == self.cap else "iterate"
        self.next_at += self.interval()
        return what

    def resume_at(self, now: float, missed: int) -> None:
        """Start at `now`, as a node that comes back to a run under way: the `missed`
        iterations count as done."""
        self.iterations, self.next_at = missed, now

    def set_timer(self, at: float, event: Any) -> None:
        self._seq += 1
        heapq.heappush(self._timers, (at, self._seq, event))

    def next_due(self) -> float | None:
        """When the next event falls, an iteration or a timer (None: nothing is left)."""
        due = [] if self.finished else [self.next_at]
        if self._timers:
            due.append(self._timers[0][0])
        return min(due) if due else None

    def pop_timer(self, now: float) -> Any:
        """The earliest timer due by `now`, taken off the clock; None if none is."""
        if self._timers and self._timers[0][0] <= now:
            return heapq.heappop(self._timers)[2]
        return None


@dataclass(frozen=True, slots=True)
class RunClock:
    """A run's epochs and cap: epoch e starts at e·R (R = `rewire_every` iterations), and a
    node does `iterations` iterations of 1 ± `jitter` each after a start phase below 1."""

    rewire_every: float
    iterations: int
    jitter: float

    def epoch_at(self, now: float) -> int:
        """The epoch `now` falls in (0 before the run starts)."""
        return max(0, math.floor(now / self.rewire_every))

    def start_of(self, epoch: int) -> float:
        return epoch * self.rewire_every

    def publish_next(self, now: float, made: int, ahead: int) -> bool:
        """Whether epoch number `made` (the next one) is due by `now`, when epochs are
        published `ahead` epochs before they start."""
        return now >= (made - ahead) * self.rewire_every

    def last_begun(self, now: float) -> bool:
        """Every node has begun its last iteration, or will within one."""
        return now > self.iterations - 1

    @property
    def limit(self) -> float:
        """Past it every node that kept its schedule is done: its slowest schedule (every
        iteration 1 + jitter) and 3 iterations of slack; a run still going is stalled."""
        return self.iterations * (1.0 + self.jitter) + 3.0
