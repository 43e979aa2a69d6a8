"""Sans-I/O node logic for the sharing experiments (DESIGN.md §3, §6, §7).

A node is called with events and returns actions (`tartarus_py.events`); it never touches a
clock, a socket or simpy. The same objects run under the `sim` backend, in a zenoh node process
and in tests with no backend at all.

- `BroadcastNode`: social learning; after each evaluation a champion above the share
  threshold is broadcast to the current neighbours.
- `IPMNode`: encapsulated learning; sharing happens only through the iPkts it hosts.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Protocol

import numpy as np

from tartarus_py.agents.social import Learner
from tartarus_py.events import Action, Broadcast, Send
from tartarus_py.ipm.host import HelloTimeout, IPktHost
from tartarus_py.ipm.ipkt import Payload
from tartarus_py.messages import Controller, Hello, HelloReply, Migrate

__all__ = ["BroadcastNode", "IPMNode", "NodeLogic"]


class NodeLogic(Protocol):
    """What a backend drives. `now` is the backend's clock, in iterations."""

    id: int
    rejected: Counter[str]

    @property
    def solved(self) -> bool: ...
    def on_start(self, now: float) -> list[Action]: ...
    def on_iteration(self, now: float) -> list[Action]: ...
    def on_message(self, now: float, src: int, msg: Any) -> list[Action]: ...
    def on_timer(self, now: float, event: Any) -> list[Action]: ...
    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]: ...


class _Node:
    """What every node does: learn, answer hellos, count what it refuses."""

    def __init__(self, node_id: int, learner: Learner) -> None:
        self.id = node_id
        self.learner = learner
        self.rejected: Counter[str] = Counter()

    @property
    def solved(self) -> bool:
        return self.learner.es.solved

    def on_start(self, now: float) -> list[Action]:
        return []

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        if type(msg) is Hello:
            return [Send(dst=src, msg=HelloReply(seq=msg.seq))]
        self.rejected["unexpected"] += 1
        return []

    def on_timer(self, now: float, event: Any) -> list[Action]:
        return []

    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]:
        return []


class BroadcastNode(_Node):
    """Social learning (Heinerman et al.): share the champion whenever it is good enough."""

    def __init__(self, node_id: int, learner: Learner, *, share_fitness: float) -> None:
        super().__init__(node_id, learner)
        self.share_fitness = share_fitness

    def on_iteration(self, now: float) -> list[Action]:
        self.learner.step()
        es = self.learner.es
        if es.fitness > self.share_fitness:
            return [
                Broadcast(
                    msg=Controller(
                        payload=Payload(weights=es.champion.tolist(), fitness=es.fitness)
                    )
                )
            ]
        return []

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        if type(msg) is Controller:
            self.learner.receive(np.asarray(msg.payload.weights, dtype=float))
            return []
        return super().on_message(now, src, msg)


class IPMNode(_Node):
    """Encapsulated learning plus an iPkt host (DESIGN.md §7)."""

    def __init__(self, node_id: int, learner: Learner, host: IPktHost) -> None:
        super().__init__(node_id, learner)
        self.host = host

    def on_iteration(self, now: float) -> list[Action]:
        self.learner.step()
        return self.host.after_iteration()

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        kind = type(msg)
        if kind is HelloReply:
            self.host.on_reply(src, msg.seq)
            return []
        if kind is Migrate:
            if not self.host.arrive(msg.ipkt):
                self.rejected["untrusted"] += 1
            return []
        return super().on_message(now, src, msg)

    def on_timer(self, now: float, event: Any) -> list[Action]:
        if type(event) is HelloTimeout:
            return self.host.on_timeout(event)
        return []

    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]:
        if type(msg) is Migrate:
            self.host.on_send_failed(msg)
        return []
