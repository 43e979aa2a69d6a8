"""A zenoh node's links: the topology epochs it knows, and the subscriptions that follow them.

The node subscribes to the `tx` key of every node that is its neighbour in the next epoch,
the current one or the three before it (under load a frame can sit in its sender's zenoh
queue for over an epoch; a narrower window lost 0.1-0.45 % of frames with 100 nodes). Every
frame carries the epoch its sender was in; it is taken as received only if the sender was a
neighbour in that epoch (`admit`), so delivery follows the edges at send time whatever the
delay (docs/interpretations.md, "Edges at send time across processes").
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.control import Epoch
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import direct

__all__ = ["KEEP_EPOCHS", "Links"]

KEEP_EPOCHS = 8
WINDOW = (-3, -2, -1, 0, 1)  # the epochs around the current one a node listens in


class Links:
    """Node `me`'s epochs (epoch -> its neighbours) and its zenoh subscriptions and inbox
    publishers. `deliver(frame, src)` is what a subscription hands a frame to."""

    def __init__(
        self, session: Any, keys: Keys, me: int, deliver: Callable[[bytes, int], None]
    ) -> None:
        self.session, self.keys, self.me, self.deliver = session, keys, me, deliver
        self.adj: dict[int, frozenset[int]] = {}
        self.sorted_adj: dict[int, tuple[int, ...]] = {}
        self.subs: dict[int, Any] = {}  # neighbour id -> subscriber of its tx key
        self.rx_pubs: dict[int, Any] = {}
        self.sub_epoch: int | None = None

    def add(self, epochs: list[Any], now: float | None, rewire_every: float) -> None:
        """Learn epochs (from the controller's publication or query answer)."""
        for ep in epochs:
            if isinstance(ep, Epoch) and self.me < len(ep.adj):
                nbrs = ep.adj[self.me]
                self.adj[ep.epoch] = frozenset(nbrs)
                self.sorted_adj[ep.epoch] = tuple(sorted(nbrs))
        for old in sorted(self.adj)[:-KEEP_EPOCHS]:
            del self.adj[old], self.sorted_adj[old]
        if self.adj:
            self.follow(now, rewire_every)

    def epoch(self, now: float | None, rewire_every: float) -> int:
        """The epoch to send in: the current one by the clock (`now` in iterations; None
        before go), or the newest known before it."""
        e = math.floor(now / rewire_every) if now is not None else 0
        if e in self.adj:
            return e
        known = [k for k in self.adj if k <= e]
        return max(known) if known else min(self.adj)

    def admit(self, env: Any, rejected: Counter[str]) -> bool:
        nbrs = self.adj.get(env.epoch)
        if nbrs is None:
            rejected["epoch"] += 1
            return False
        # Not a link in the epoch it was sent in: the sender did not send it to us.
        return env.src in nbrs

    def follow(self, now: float | None, rewire_every: float) -> None:
        """Subscribe to the neighbours of the epochs around the current one, and only them."""
        e = self.epoch(now, rewire_every) if self.adj else 0
        self.sub_epoch = e
        want: set[int] = set()
        for k in WINDOW:
            want |= self.adj.get(e + k, frozenset())
        have = set(self.subs)
        if want == have:
            return
        deliver = self.deliver
        for j in want - have:
            self.subs[j] = self.session.declare_subscriber(
                self.keys.tx(j), direct(lambda x, j=j: deliver(x.payload.to_bytes(), j))
            )
        for j in have - want:
            self.subs.pop(j).undeclare()

    def rx_pub(self, dst: int) -> Any:
        """The publisher of node `dst`'s inbox (declared on first use)."""
        pub = self.rx_pubs.get(dst)
        if pub is None:
            pub = self.session.declare_publisher(
                self.keys.rx(dst), congestion_control=zenoh.CongestionControl.BLOCK
            )
            self.rx_pubs[dst] = pub
        return pub

    def close(self) -> None:
        for obj in [*self.subs.values(), *self.rx_pubs.values()]:
            try:
                obj.undeclare()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
