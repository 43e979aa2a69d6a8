"""A node's iteration clock, sans I/O (docs/architecture.md, "Time"): when its iterations and
timers fall, in iterations of its run's clock. Both backends drive it, the sim backend as
simpy timeouts, a zenoh node against its wall clock, so the schedule is one piece of code."""

from __future__ import annotations

import heapq
from typing import Any

__all__ = ["IterationClock"]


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
