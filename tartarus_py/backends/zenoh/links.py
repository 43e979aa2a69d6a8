"""A zenoh node's links: the topology epochs it knows, and the inboxes it sends to.

Every node listens on its inbox (`tartarus/<run>/node/<id>/rx/*`); a sender puts a broadcast
on the inbox of each of its neighbours in the epoch it sends in, and a unicast on one, under
its own id (`.../rx/<src>`). So no subscription follows the topology and zenoh delivers
exactly along the emulated edges. Every
frame carries the epoch its sender was in; a receiver takes it only if the sender was its
neighbour in that epoch (`admit`), so delivery follows the edges at send time whatever the
delay (docs/interpretations.md, "Edges at send time across processes"), and only once, and
only if it was addressed to it (a replay window per sender; docs/zenoh.md, "Frames and
identities"). A node remembers
`KEEP_EPOCHS` epochs, so that a frame that waited in a queue is still judged by the epoch it
was sent in.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.control import AHEAD, Share
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.core.clock import RunClock
from tartarus_py.core.replay import ReplayWindow

__all__ = ["KEEP_EPOCHS", "Links"]

KEEP_EPOCHS = 64
BLOCK = zenoh.CongestionControl.BLOCK


class Links:
    """Node `me`'s epochs (epoch -> its neighbours) and the publishers of its peers' inboxes."""

    def __init__(
        self, session: Any, keys: Keys, me: int, door: Callable[[Any], str | None] | None = None
    ) -> None:
        self.session, self.keys, self.me = session, keys, me
        # Why a message is not the run's (an iPkt host's `door`), checked before the frame
        # counts as received: a forgery is refused and counted, never received.
        self.door = door
        self.adj: dict[int, frozenset[int]] = {}
        self.sorted_adj: dict[int, tuple[int, ...]] = {}
        self.inboxes: dict[int, Any] = {}  # peer -> the key of our frames in its inbox
        self.prompt_inboxes: dict[int, Any] = {}  # ... of our frames it answers at once
        self.window = ReplayWindow()

    def add(self, shares: list[Any]) -> None:
        """Learn our shares of epochs (the controller's publications or query answers)."""
        for sh in shares:
            if isinstance(sh, Share) and sh.node == self.me:
                self.adj[sh.epoch] = frozenset(sh.nbrs)
                self.sorted_adj[sh.epoch] = tuple(sorted(sh.nbrs))
        for old in sorted(self.adj)[:-KEEP_EPOCHS]:
            del self.adj[old], self.sorted_adj[old]

    def epoch(self, now: float | None, clock: RunClock) -> int:
        """The epoch to send in: the current one by the clock (`now` in iterations; None
        before go), or the newest known before it."""
        e = clock.epoch_at(now) if now is not None else 0
        if e in self.adj:
            return e
        known = [k for k in self.adj if k <= e]
        return max(known) if known else min(self.adj)

    def admit(self, env: Any, rejected: Counter[str]) -> bool:
        nbrs = self.adj.get(env.epoch)
        if nbrs is None:
            # Beyond what the controller can have published (AHEAD epochs past the newest
            # we know, and one for a publication on its way): a forgery, not the run's loss.
            future = self.adj and env.epoch > max(self.adj) + AHEAD + 1
            rejected["epoch-future" if future else "epoch"] += 1
            return False
        # Not a link in the epoch it was sent in: it was not sent to us (a forged address).
        if env.src not in nbrs:
            rejected["not-a-neighbour"] += 1
            return False
        if env.dst != -1 and env.dst != self.me:  # a unicast to another node, re-sent here
            rejected["not-addressed"] += 1
            return False
        if not self.window.fresh(env.src, env.seq):
            rejected["replay"] += 1
            return False
        # After the window, so that a flood of replays costs what it did before the door.
        if self.door is not None and (why := self.door(env)) is not None:
            rejected[why] += 1
            return False
        return True

    def put(self, dsts: tuple[int, ...], frame: bytes, prompt: bool = False) -> int:
        """The frame into each destination's inbox (`prompt`: the one that wakes it); the
        number of puts zenoh refused (no router at this moment: the node learns on)."""
        dropped = 0
        inboxes, put = self.prompt_inboxes if prompt else self.inboxes, self.session.put
        for d in dsts:
            key = inboxes.get(d)
            if key is None:
                where = self.keys.now(d, self.me) if prompt else self.keys.rx(d, self.me)
                key = inboxes[d] = zenoh.KeyExpr(where)
            try:
                put(key, frame, congestion_control=BLOCK)
            except zenoh.ZError:
                dropped += 1
        return dropped
