"""Who of a run's nodes is still there, judged by the controller from signed frames only
(docs/zenoh.md, "What happens in a run").

A node is alive from its signed readiness (its first status) on; its statuses, at least every
STATUS_EVERY_S, are its heartbeat. A node started here whose process lives but is silent for
`hung_s` is hung (SIGSTOPped, stuck) and evicted; a node from elsewhere silent for
GONE_GRACE_S is dead. A router that goes away silences everyone, which is nobody's death.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterator

__all__ = ["GONE_GRACE_S", "HUNG_S", "PEERS", "RELATIVE", "Heartbeats", "usual"]

GONE_GRACE_S = 20.0
"""A node from elsewhere silent this long and two periods more (router in reach; or 5 periods
if longer) is dead. Longer than a robot's body takes to give up a silent brick
(scenarios/nxt_link.py GIVE_UP_S, 17.5 s) in the middle of an iteration, during which its node
sends nothing: a Bluetooth stall it rides out is no death. A node that fails cleanly says so
at once (lives.py `leave`)."""
HUNG_S = 3.0  # a node started here silent this long (six heartbeats) is hung
PEERS = 0.5  # ... and RELATIVE times longer than this quantile of its peers' silences
RELATIVE = 4.0


def usual(silences: list[float]) -> float:
    """The swarm's usual silence: the PEERS quantile of `silences` (not empty). A silence
    RELATIVE times longer than this is one's own, not the machine's load."""
    quiet = sorted(silences)
    return quiet[min(len(quiet) - 1, int(PEERS * len(quiet)))]


class Heartbeats:
    """When each node was last heard from; `silent` names the ones to give up on."""

    def __init__(self, period: float, router_grace: float = 60.0) -> None:
        # An iteration (a robot's evaluation) may take a period: silence is judged against it.
        self.hung_s = max(HUNG_S, 5 * period)
        # A robot is silent for an iteration and the body's retries on top of it.
        self.gone_s = max(GONE_GRACE_S + 2 * period, self.hung_s)
        self.heard: dict[int, float] = {}
        self.router_grace = router_grace  # a router away this long is lost
        self.away_since: float | None = None
        self.router_lost = False

    def beat(self, node: int, at: float) -> bool:
        """A valid status of `node` at `at`; True the first time (its readiness)."""
        first = node not in self.heard
        self.heard[node] = at
        return first

    def heard_all(self, nodes: Collection[int], at: float) -> bool:
        """Every one of `nodes` heard within `hung_s` of `at` (still there, still working)."""
        return all(at - self.heard.get(i, float("-inf")) <= self.hung_s for i in nodes)

    def router(self, present: bool, at: float) -> None:
        """Whether our router is there at `at`. While it is away every node is silent, and
        none of it is a death; away for `router_grace` s, it is lost (`router_lost`)."""
        if present:
            self.away_since = None
            return
        self.heard = dict.fromkeys(self.heard, at)
        self.away_since = self.away_since or at
        if at - self.away_since > self.router_grace:
            self.router_lost = True

    def silent(
        self,
        at: float,
        started_here: Collection[int],
        gone: Collection[int],
        busy: Callable[[int], bool],
    ) -> Iterator[tuple[int, bool]]:
        """(node, hung) for each node not in `gone` silent past its bound at `at`; a node
        `busy` (running a robot's test phase, which sends nothing) is not judged.

        Silence is judged against the swarm's: a node is given up on only when it is silent
        RELATIVE times longer than most of its peers (their PEERS quantile). A loaded machine
        slows every node, and a controller that was itself held up hears nobody: then the
        quantile grows with them and nobody is evicted. A stopped node, among peers heard
        every half second, still goes after its bound."""
        judged = [(i, at - since) for i, since in self.heard.items() if not (i in gone or busy(i))]
        if not judged:
            return
        typical = usual([s for _, s in judged])
        for i, silence in judged:
            if silence <= RELATIVE * typical:
                continue
            if i in started_here:
                # Its process lives (an exit is seen first) but says nothing. The router has
                # cut it off (a stalled receiver blocks others at most wait_before_close,
                # session.py); the run goes on without it.
                if silence > self.hung_s:
                    yield i, True
            elif silence > self.gone_s:
                yield i, False
