"""Node logic of the OR-gate sharing experiment (docs/architecture.md, "Experiments").

- `BroadcastNode`: social learning; after each evaluation a champion above the share
  threshold is broadcast to the current neighbours (a `Controller` message).
- `IPMNode`: encapsulated learning; sharing happens only through the iPkts it hosts.

Both answer hellos; the iPkt protocol itself is the host's (`tartarus_py.ipm.host`). The
no-sharing control (`none`) is an `IPMNode` that hosts no iPkt. Both report their learner's
lineage, if it keeps one (docs/interpretations.md, "Lineage and the no-sharing control").
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import msgspec
import numpy as np

from tartarus_py.agents.social import KeepsLineage
from tartarus_py.core.actions import Action, Broadcast
from tartarus_py.core.node import NodeBase
from tartarus_py.ipm.host import IPktHost, answer_hello
from tartarus_py.ipm.ipkt import Payload

__all__ = ["BroadcastNode", "Controller", "IPMNode", "OrGateResult"]


_Print = Annotated[str, msgspec.Meta(pattern="^[0-9a-f]{16}$")] | None  # a fingerprint or none
_Time = Annotated[float, msgspec.Meta(ge=0, le=2.0**40)]


class OrGateResult(msgspec.Struct, forbid_unknown_fields=True):
    """What a node reports (`result()`), as the controller checks it: its lineage log, each
    record [t, fingerprint, parent, via] (agents/social.py, Lineage), and records dropped."""

    lineage: Annotated[
        list[tuple[_Time, _Print, _Print, Literal["own", "shared"]]],
        msgspec.Meta(max_length=1 << 16),
    ] = []
    lineage_dropped: Annotated[int, msgspec.Meta(ge=0, le=2**53)] = 0


class Controller(msgspec.Struct, frozen=True, tag="ctl", forbid_unknown_fields=True):
    """Broadcast sharing (social learning): a node's champion and its fitness."""

    kind: ClassVar[str] = "controller"
    payload: Payload


class _Node(NodeBase):
    """What both nodes do: learn, answer hellos, count what they refuse."""

    def __init__(self, node_id: int, learner: Any) -> None:
        super().__init__(node_id)
        self.learner = learner
        self.lineage = learner.lineage if isinstance(learner, KeepsLineage) else None

    @property
    def solved(self) -> bool:
        return self.learner.es.solved

    def counters(self) -> dict[str, int]:
        return {"evaluations": self.learner.evaluations, "migrations": 0, "hello_rounds": 0}

    def result(self) -> dict[str, Any]:
        """Where its solutions came from, for the results row's lineage measures."""
        lineage = self.lineage
        if lineage is None:
            return {}
        return {"lineage": lineage.log, "lineage_dropped": lineage.dropped}

    def learn(self, now: float) -> None:
        """One evaluation, ending at `now`; its change of solution is logged at that time."""
        self.learner.step()
        if self.lineage is not None:
            self.lineage.stamp(now, self.learner.es)

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        actions = answer_hello(src, msg)
        if actions is None:
            self.rejected["unexpected"] += 1
            return []
        return actions


class BroadcastNode(_Node):
    """Social learning (Heinerman et al.): share the champion whenever it is good enough."""

    def __init__(self, node_id: int, learner: Any, *, share_fitness: float) -> None:
        super().__init__(node_id, learner)
        self.share_fitness = share_fitness

    def on_iteration(self, now: float) -> list[Action]:
        self.learn(now)
        es = self.learner.es
        if es.fitness > self.share_fitness:
            payload = Payload(weights=es.champion.tolist(), fitness=es.fitness)
            return [Broadcast(msg=Controller(payload=payload))]
        return []

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        if type(msg) is Controller:
            if len(msg.payload.weights) == len(self.learner.es.champion):
                self.learner.receive(np.asarray(msg.payload.weights, dtype=float))
            else:
                self.rejected["payload"] += 1
            return []
        return super().on_message(now, src, msg)


class IPMNode(_Node):
    """Encapsulated learning plus an iPkt host (docs/interpretations.md, "iPkts")."""

    def __init__(self, node_id: int, learner: Any, host: IPktHost) -> None:
        super().__init__(node_id, learner)
        self.host = host

    @property
    def hosted(self) -> int:
        return self.host.hosted

    def counters(self) -> dict[str, int]:
        h = self.host
        return {
            "evaluations": self.learner.evaluations,
            "migrations": h.migrations,
            "hello_rounds": h.hellos,
            "late_replies": h.late_replies,
            **h.ledger(),
        }

    def on_iteration(self, now: float) -> list[Action]:
        self.learn(now)
        return self.host.after_iteration()

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        actions = self.host.on_message(src, msg, self.rejected)
        if actions is None:
            return super().on_message(now, src, msg)
        return actions

    def on_timer(self, now: float, event: Any) -> list[Action]:
        return self.host.on_timer(event)

    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]:
        self.host.send_failed(msg)
        return []
