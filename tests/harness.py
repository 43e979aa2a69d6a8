"""A tiny swarm harness: drives sans-I/O nodes with no backend, on a fixed adjacency.

Messages go straight through the real codec (encode at send, decode at delivery) and are
delivered in FIFO order when `pump()` is called; timers fire when `fire_timers()` is called.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from tartarus_py.agents.es import OnlineES
from tartarus_py.agents.social import Learner
from tartarus_py.ipm.host import IPktHost
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.scenarios.orgate import MAX_FITNESS, N_WEIGHTS, OrGate

from tartarus_py.codec import Codec
from tartarus_py.events import Broadcast, Schedule, Send
from tartarus_py.node import BroadcastNode, IPMNode

TASK = OrGate(0.1)
REGISTRY = ProgramRegistry.builtin()
PROGRAM_PARAMS = {"dwell": 1, "max_dwell": 10, "trigger_fitness": 0.9 * MAX_FITNESS}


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
    def __init__(self, nodes, edges) -> None:
        self.nodes = {n.id: n for n in nodes}
        self.adj = {i: set() for i in self.nodes}
        for a, b in edges:
            self.adj[a].add(b)
            self.adj[b].add(a)
        self.codec = Codec(b"h" * 32)
        self.queue: deque = deque()
        self.timers: list = []
        self.sent: list = []  # (src, dst, msg)
        self.failed: list = []

    def act(self, i: int, actions) -> None:
        for a in actions:
            if isinstance(a, Broadcast):
                for d in sorted(self.adj[i]):
                    self._send(i, d, a.msg)
            elif isinstance(a, Send):
                if a.dst in self.adj[i]:
                    self._send(i, a.dst, a.msg)
                else:
                    self.failed.append((i, a.dst, a.msg))
                    self.act(i, self.nodes[i].on_send_failed(0.0, a.dst, a.msg))
            elif isinstance(a, Schedule):
                self.timers.append((i, a.event))

    def _send(self, src, dst, msg) -> None:
        self.sent.append((src, dst, msg))
        self.queue.append((dst, self.codec.encode(src, msg)))

    def iterate(self, i: int) -> None:
        self.act(i, self.nodes[i].on_iteration(0.0))

    def pump(self) -> None:
        while self.queue:
            dst, frame = self.queue.popleft()
            env = self.codec.decode(frame)
            self.act(dst, self.nodes[dst].on_message(0.0, env.src, env.msg))

    def fire_timers(self) -> None:
        timers, self.timers = self.timers, []
        for i, event in timers:
            self.act(i, self.nodes[i].on_timer(0.0, event))
