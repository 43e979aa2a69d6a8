"""The nodes' statuses as the controller keeps them: the latest of each node, its progress,
and the solved changes the run's curve is built from (docs/zenoh.md, "The insider").

A node sends a status when its state changes and every half second, so an honest node sends
at most a few per iteration. A node account that signs statuses as fast as it can is held to
RATE_ITERATION per iteration of the run's period (plus RATE_BURST at once): the rest are
counted as `status-rate`, so it can neither grow the controller's memory nor its work without
bound. Only changes of `solved` are kept as events: a run's memory grows with what happens in
it, not with how often nodes repeat themselves.
"""

from __future__ import annotations

from collections import Counter

from tartarus_py.backends.zenoh.control import Status

__all__ = ["RATE_BURST", "RATE_ITERATION", "StatusBook"]

RATE_ITERATION = 4.0  # statuses per node per iteration of the period, at most
RATE_BURST = 200  # and this many at once


class StatusBook:
    """`state` (node -> its latest status), `progress` (node -> iterations, testing, when
    either last changed) and `events` ((t, node, solved) at each change of solved)."""

    def __init__(self, period: float, rejected: Counter[str]) -> None:
        self.rate = RATE_ITERATION / period + 2.0  # per second; + the half-second beat
        self.rejected = rejected
        self.state: dict[int, Status] = {}
        self.progress: dict[int, tuple[int, bool, float]] = {}
        self.events: list[tuple[float, int, bool]] = []
        self._heard: Counter[int] = Counter()
        self._since: dict[int, float] = {}

    def take(self, msg: Status, at: float) -> bool:
        """Keep `msg` (heard at monotonic time `at`); False if its node is over its rate."""
        node = msg.node
        self._heard[node] += 1
        since = self._since.setdefault(node, at)
        if self._heard[node] > RATE_BURST + self.rate * (at - since):
            self.rejected["status-rate"] += 1
            return False
        old = self.state.get(node)
        if old is None or old.iterations != msg.iterations or old.testing != msg.testing:
            self.progress[node] = (msg.iterations, msg.testing, at)
        self.state[node] = msg
        if old is None or old.solved != msg.solved:
            self.events.append((msg.t, node, msg.solved))
        return True
