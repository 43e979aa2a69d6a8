"""A tiny swarm harness: drives sans-I/O nodes with no backend, on a fixed adjacency.

It is one more driver of the one interpreter (tartarus_py/core/interpreter.py): messages go
through the real codec (encode at send, decode at delivery) and are delivered in FIFO order
when `pump()` is called; timers fire when `fire_timers()` is called.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from tartarus_py.agents.es import OnlineES
from tartarus_py.agents.social import Learner
from tartarus_py.core.accounting import Accounting
from tartarus_py.core.interpreter import Interpreter
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import BroadcastNode, IPMNode
from tartarus_py.ipm.host import IPktHost
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.scenarios.orgate import MAX_FITNESS, N_WEIGHTS, OrGate

TASK = OrGate(0.1)
REGISTRY = ProgramRegistry.builtin()
PROGRAM_PARAMS = {"dwell": 1, "max_dwell": 10, "trigger_fitness": 0.9 * MAX_FITNESS}
WIRE = OrGateSharing.wire


def learner(seed: int, *, p_reeval: float = 0.2, p_social: float = 0.0) -> Learner:
    rng = np.random.default_rng(seed)
    w = rng.uniform(-1, 1, N_WEIGHTS)
    f, s = TASK.evaluate(w)
    es = OnlineES(w, f, s, 1.0, 0.01, 4.0, 4.0)
    return Learner(es, TASK.evaluate, rng, p_reeval=p_reeval, p_social=p_social)


def solved_weights(seed: int = 3) -> np.ndarray:
    """A controller that solves the OR gate, found by the ES itself."""
    lrn = learner(seed)
    while not lrn.es.solved:
        lrn.step()
    return lrn.es.champion


def ipm_node(i: int, seed: int | None = None) -> IPMNode:
    lrn = learner(i if seed is None else seed)
    host = IPktHost(
        i,
        lrn,
        REGISTRY,
        np.random.default_rng(100 + i),
        program_params=PROGRAM_PARAMS,
        hello_timeout=0.05,
    )
    return IPMNode(i, lrn, host)


def bcast_node(i: int) -> BroadcastNode:
    return BroadcastNode(i, learner(i, p_social=0.3), share_fitness=0.3 * MAX_FITNESS)


class Harness:
    """`nodes` on the undirected `edges`, all in epoch 0; `wire`: the messages they speak."""

    def __init__(self, nodes, edges, wire=WIRE) -> None:
        self.nodes = {n.id: n for n in nodes}
        self.adj = {i: set() for i in self.nodes}
        for a, b in edges:
            self.adj[a].add(b)
            self.adj[b].add(a)
        self.codec = wire.codec(b"h" * 32)
        self.acc = Accounting(max(self.nodes) + 1, "unicast", wire.kinds)
        self.queue: deque = deque()
        self.timers: list = []
        self.sent: list = []  # (src, dst, msg)
        self.interp = Interpreter(
            self.nodes, self.codec, self.acc, wire.kind_of, self, trace=self._trace
        )

    @property
    def failed(self) -> int:
        """Sends to a node that was not a neighbour (the node was told)."""
        return sum(self.interp.undeliverable.values())

    # --- Port -----------------------------------------------------------------------------

    def now(self) -> float:
        return 0.0

    def links(self, node):
        return 0, tuple(sorted(self.adj[node])), self.adj[node]

    def send(self, src, dsts, frame, broadcast, prompt=False) -> None:
        self.queue.append((src, dsts, frame))

    def set_timer(self, node, delay, event) -> None:
        self.timers.append((node, event))

    def _trace(self, now, src, dsts, msg, nbytes) -> None:
        self.sent.extend((src, d, msg) for d in dsts)

    # --- driving --------------------------------------------------------------------------

    def iterate(self, i: int) -> None:
        self.interp.iterate(i)

    def pump(self) -> None:
        while self.queue:
            src, dsts, frame = self.queue.popleft()
            self.interp.deliver(frame, dsts, src)

    def fire_timers(self) -> None:
        timers, self.timers = self.timers, []
        for i, event in timers:
            self.interp.timer(i, event)
