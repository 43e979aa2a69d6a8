"""The embedded backend: all nodes in one process, simpy virtual time (DESIGN.md §3, §4).

Time is counted in iterations. Each node iterates with its own jitter (1 ± jitter, drawn per
iteration from the node's timing generator), after a random start phase in [0, 1). A message is
delivered after `latency` to the neighbours the sender had *when it sent*; the frame is the
codec's real bytes, decoded (MAC and schema checked) at delivery. After `quiesce()` no node
starts an iteration or sends anything, while messages already in flight are still delivered and
counted, so no transmission is half-counted at the end of a run.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import simpy

from tartarus_py.accounting import Accounting
from tartarus_py.codec import Codec, Rejected
from tartarus_py.events import Broadcast, Schedule, Send
from tartarus_py.messages import KIND
from tartarus_py.node import NodeLogic
from tartarus_py.topology import Topology

__all__ = ["SimBackend"]

# trace(now, src, dsts, msg, nbytes) is called at every transmission (tests use it).
Trace = Callable[[float, int, tuple[int, ...], Any, int], None]


class SimBackend:
    def __init__(
        self,
        nodes: Sequence[NodeLogic],
        topology: Topology,
        accounting: Accounting,
        codec: Codec,
        timing: Sequence[np.random.Generator],
        *,
        iterations: int,
        rewire_every: float,
        latency: float,
        jitter: float,
        on_solved: Callable[[float, int, bool], None] | None = None,
        trace: Trace | None = None,
    ) -> None:
        self.env = simpy.Environment()
        self.nodes = list(nodes)
        self.topology = topology
        self.acc = accounting
        self.codec = codec
        self.timing = timing
        self.iterations = iterations
        self.rewire_every = rewire_every
        self.latency = latency
        self.jitter = jitter
        self.on_solved = on_solved
        self.trace = trace
        self.quiesced = False
        self.finished = 0
        self.undeliverable = 0
        self.rejected: Counter[str] = Counter()
        self._solved = [n.solved for n in self.nodes]

    # --- driving ---------------------------------------------------------------------------

    def run(self) -> float:
        """Run until every node reached the cap or `quiesce()` was called; return the end time."""
        env = self.env
        for i in range(len(self.nodes)):
            env.process(self._node(i))
        env.process(self._rewire())
        self.end_time = 0.0
        env.run()
        return self.end_time

    def quiesce(self) -> None:
        if not self.quiesced:
            self.quiesced = True
            self.end_time = self.env.now

    def _node(self, i: int):
        env, node, rng, j = self.env, self.nodes[i], self.timing[i], self.jitter
        yield env.timeout(rng.random())
        if self.quiesced:
            return
        self._dispatch(i, node.on_start(env.now))
        for _ in range(self.iterations):
            yield env.timeout(1.0 + j * (2.0 * rng.random() - 1.0) if j else 1.0)
            if self.quiesced:
                return
            self._dispatch(i, node.on_iteration(env.now))
            self._check(i)
        self.finished += 1
        if self.finished == len(self.nodes):
            self.quiesce()

    def _rewire(self):
        while True:
            yield self.env.timeout(self.rewire_every)
            if self.quiesced:
                return
            self.topology.advance()

    def _check(self, i: int) -> None:
        s = self.nodes[i].solved
        if s != self._solved[i]:
            self._solved[i] = s
            if self.on_solved is not None:
                self.on_solved(self.env.now, i, s)

    # --- actions -----------------------------------------------------------------------------

    def _dispatch(self, i: int, actions: list) -> None:
        if self.quiesced or not actions:
            return
        for a in actions:
            kind = type(a)
            if kind is Broadcast:
                self._transmit(i, self.topology.adj[i], a.msg, True)
            elif kind is Send:
                if a.dst in self.topology.adj_sets[i]:
                    self._transmit(i, (a.dst,), a.msg, False)
                else:
                    self.undeliverable += 1
                    self._dispatch(i, self.nodes[i].on_send_failed(self.env.now, a.dst, a.msg))
            elif kind is Schedule:
                ev = self.env.timeout(a.delay)
                ev.callbacks.append(lambda _ev, i=i, e=a.event: self._timer(i, e))
            else:
                raise TypeError(f"node {i} returned {a!r}, which is not an action")

    def _transmit(self, src: int, dsts: tuple[int, ...], msg: Any, broadcast: bool) -> None:
        frame = self.codec.encode(src, msg, self.topology.epoch)
        self.acc.transmit(src, KIND[type(msg)], len(frame), len(dsts), broadcast)
        if self.trace is not None:
            self.trace(self.env.now, src, dsts, msg, len(frame))
        if dsts:
            self.deliver(src, dsts, frame, self.latency)

    def deliver(self, src: int, dsts: tuple[int, ...], frame: bytes, delay: float) -> None:
        """Put `frame` on the links to `dsts`; it arrives after `delay` (tests inject here)."""
        ev = self.env.timeout(delay)
        ev.callbacks.append(lambda _ev: self._arrive(src, dsts, frame))

    def _arrive(self, src: int, dsts: tuple[int, ...], frame: bytes) -> None:
        # Frames are immutable and decoding is deterministic, so one decode serves every receiver.
        try:
            envelope = self.codec.decode(frame)
            if envelope.src != src:
                raise Rejected("source")
        except Rejected as exc:
            # A refused frame is counted per receiver, not as a receive of any message kind.
            self.rejected[exc.reason] += len(dsts)
            return
        msg = envelope.msg
        kind = KIND[type(msg)]
        now = self.env.now
        for d in dsts:
            self.acc.receive(d, kind, len(frame))
            if not self.quiesced:
                self._dispatch(d, self.nodes[d].on_message(now, src, msg))
                self._check(d)

    def _timer(self, i: int, event: Any) -> None:
        if not self.quiesced:
            self._dispatch(i, self.nodes[i].on_timer(self.env.now, event))
