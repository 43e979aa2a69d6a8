"""A learning robot as node logic (DESIGN.md §3, §8): its learner, its body, its sharing.

`Trainer` runs a learner on a body: control steps until the learner ends an iteration, the
scenario's reward after each step, the light schedule applied between iterations when the
body is simulated. `RobotNode` puts a trainer behind the same event interface as the
emulator's nodes, so the sim backend (and a zenoh node process) drives robots exactly as it
drives the sharing experiment: `on_iteration` is one iteration of Algorithm 1; antibodies
travel as `Antibodies` broadcasts or inside iPkts.
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from tartarus_py.agents.immune import SharedAntibody
from tartarus_py.events import Action, Broadcast, Send
from tartarus_py.ipm.host import HelloTimeout, IPktHost
from tartarus_py.ipm.ipkt import Payload
from tartarus_py.messages import Antibodies, Hello, HelloReply, Migrate
from tartarus_py.scenarios.body import Body, Reading
from tartarus_py.scenarios.tasks import LightSchedule, Scenario

__all__ = ["RobotNode", "Trainer"]


class Trainer:
    """One robot's training loop, body-agnostic. With a simulated body (it has `.arena`),
    `light` switches the arena's light per iteration; a real robot's light is the room's."""

    def __init__(
        self,
        body: Body,
        learner: Any,
        scenario: Scenario,
        light: LightSchedule,
        light_threshold: float,
    ) -> None:
        self.body = body
        self.learner = learner
        self.scenario = scenario
        self.light = light
        self.threshold = light_threshold
        self.reading: Reading | None = None
        self.steps = 0
        self.light_log: list[bool] = []

    def _apply_light(self) -> None:
        arena = getattr(self.body, "arena", None)
        on = self.light.on(self.learner.iteration + 1)
        if arena is not None:
            arena.light_on = on
        self.light_log.append(on)

    def start(self, seed: int | None) -> None:
        self.reading = self.body.reset(seed)
        self._apply_light()

    def iteration(self) -> dict[str, Any]:
        """Run control steps until the learner ends one iteration; return its log record."""
        lrn, body, sc, thr = self.learner, self.body, self.scenario, self.threshold
        reading = self.reading
        while True:
            left, right = lrn.act(reading)
            reading = body.step(left, right)
            self.steps += 1
            if lrn.feedback(reading, sc.reward(reading, thr)):
                break
        self.reading = reading
        record = lrn.log[-1]
        record["light"] = self.light_log[-1]
        self._apply_light()
        return record


class RobotNode:
    """Node logic of a learning robot. `sharing`: none, bcast or ipkt."""

    def __init__(
        self,
        node_id: int,
        trainer: Trainer,
        *,
        sharing: str,
        share_c: float,
        host: IPktHost | None = None,
        ipkt_ids: tuple[int, ...] = (),
        policy: str = "conscientious",
    ) -> None:
        self.id = node_id
        self.trainer = trainer
        self.learner = trainer.learner
        self.sharing = sharing
        self.share_c = share_c
        self.host = host
        self._to_launch = list(ipkt_ids)  # launched once there is an antibody to carry
        self.policy = policy
        self.rejected: Counter[str] = Counter()

    @property
    def solved(self) -> bool:
        return False  # a learning run has no "solved" state; it runs its iterations

    def on_start(self, now: float) -> list[Action]:
        return []

    def on_iteration(self, now: float) -> list[Action]:
        self.trainer.iteration()
        if self.sharing == "bcast":
            items = [
                Payload(
                    weights=s.weights.tolist(), fitness=s.concentration, paratope=list(s.paratope)
                )
                for s in self.learner.shareable(self.share_c)
            ]
            return [Broadcast(msg=Antibodies(items=items[:256]))] if items else []
        if self.host is not None:
            while self._to_launch and self.host.launch(self._to_launch[0], self.policy, now):
                self._to_launch.pop(0)
            return self.host.after_iteration()
        return []

    def on_message(self, now: float, src: int, msg: Any) -> list[Action]:
        kind = type(msg)
        if kind is Antibodies:
            self.learner.receive(
                [
                    SharedAntibody(
                        tuple(p.paratope), np.asarray(p.weights, dtype=float), p.fitness, src
                    )
                    for p in msg.items
                    if len(p.paratope) == 4
                ]
            )
            return []
        if kind is Hello:
            return [Send(dst=src, msg=HelloReply(seq=msg.seq))]
        if kind is HelloReply and self.host is not None:
            self.host.on_reply(src, msg.seq)
            return []
        if kind is Migrate and self.host is not None:
            if len(msg.ipkt.payload.paratope) != 4 or not self.host.arrive(msg.ipkt):
                self.rejected["untrusted"] += 1
            return []
        self.rejected["unexpected"] += 1
        return []

    def on_timer(self, now: float, event: Any) -> list[Action]:
        if type(event) is HelloTimeout and self.host is not None:
            return self.host.on_timeout(event)
        return []

    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]:
        if type(msg) is Migrate and self.host is not None:
            self.host.on_send_failed(msg)
        return []
