"""Asking a run's controller, from a node process: its spec, and an id for a node that joins.

A node the launcher starts knows its run and id. A node started elsewhere (`tartarus node
--connect`, on a robot or another machine) finds the run that waits for nodes, claims an id
from the controller, and only then builds its node; a claim of an id that is alive, or that
the controller started itself, is refused with one line. Both sides of that exchange live
here: the queries a node makes, and `JoinSlots`, the controller's book of the ids it keeps
for nodes from elsewhere (the last `join` ids of the run).
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

from tartarus_py.backends.zenoh.control import (
    JOINER,
    ControlEnvelope,
    Join,
    Refused,
    Slot,
    Spec,
    from_controller,
)
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import ZenohError
from tartarus_py.core.codec import Codec

__all__ = ["CLAIM_S", "JoinSlots", "claim_id", "fetch_spec", "find_run", "query_controller"]

CLAIM_S = 15.0  # a claim not followed by the node's liveliness token is released after this


def query_controller(
    session: Any, ctl: Codec, key: str, msg: Any, timeout: float, rejected: Counter[str]
) -> list[Any]:
    """The controller's valid answers to a query on `key` (`msg` as its payload, if any);
    refused frames are counted in `rejected`."""
    payload = None if msg is None else ctl.seal(ControlEnvelope(JOINER, msg))
    out = []
    for reply in session.get(key, payload=payload, timeout=timeout):
        if reply.ok is not None:
            msg = from_controller(ctl, reply.ok.payload.to_bytes(), rejected)
            if msg is not None:
                out.append(msg)
    return out


def find_run(session: Any, ctl: Codec, endpoint: str, rejected: Counter[str]) -> str:
    """The one run at the router that waits for nodes to join."""
    answers = query_controller(
        session, ctl, Keys.JOIN_ALL, Join(node=-1, claim=False), 5.0, rejected
    )
    runs = sorted({m.run for m in answers if isinstance(m, Slot)})
    if not runs:
        raise ZenohError(
            f"no run at {endpoint} waits for nodes to join (or the swarm key is not its "
            "controller's)"
        )
    if len(runs) > 1:
        raise ZenohError(f"several runs wait for nodes ({', '.join(runs)}): give --run")
    return runs[0]


def claim_id(session: Any, ctl: Codec, keys: Keys, want: int, rejected: Counter[str]) -> int:
    """The id the controller grants (`want`, or any free one for -1); refusals are errors."""
    for m in query_controller(session, ctl, keys.join, Join(node=want, claim=True), 10.0, rejected):
        if isinstance(m, Slot) and m.node >= 0:
            return m.node
        if isinstance(m, Refused):
            raise ZenohError(m.reason)
    raise ZenohError(f"the controller of run {keys.run} did not answer the join")


def fetch_spec(session: Any, ctl: Codec, keys: Keys, endpoint: str, timeout: float) -> Spec:
    refused: Counter[str] = Counter()
    for msg in query_controller(session, ctl, keys.spec, None, timeout, refused):
        if isinstance(msg, Spec):
            return msg
    if refused:
        raise ZenohError(
            f"the spec of run {keys.run} was refused: is the swarm key the controller's?"
        )
    raise ZenohError(f"no controller answers for run {keys.run} at {endpoint}")


class JoinSlots:
    """The controller's side: ids n-join..n-1 wait for nodes from elsewhere."""

    def __init__(self, run: str, nodes: int, join: int) -> None:
        self.run, self.nodes = run, nodes
        self.slots = range(nodes - join, nodes)
        self.claims: dict[int, float] = {}  # slot -> when it was claimed
        self.closed = False

    def close(self) -> None:
        """The run has started: nobody joins any more."""
        self.closed = True

    def answer(self, m: Join, alive: set[int]) -> Any:
        """A Slot (granted, or -1 for a probe), a Refused, or None (a probe, nothing free)."""
        run, now = self.run, time.monotonic()
        if not m.claim:
            return Slot(run=run, node=-1) if not self.closed and self._free(alive, now) else None
        if m.node >= self.nodes:
            reason = f"node {m.node} is not in run {run} (0..{self.nodes - 1})"
            return Refused(run=run, reason=reason)
        if m.node in alive:
            return Refused(run=run, reason=f"node {m.node} of run {run} is alive already")
        if self.closed:
            return Refused(run=run, reason=f"run {run} has started: it takes no more nodes")
        free = self._free(alive, now)
        if m.node < 0:
            if not free:
                return Refused(run=run, reason=f"run {run} has no free place for another node")
            node = free[0]
        else:
            node = m.node
            if node not in self.slots:
                return Refused(
                    run=run, reason=f"node {node} of run {run} is started by its controller"
                )
            if node not in free:
                return Refused(run=run, reason=f"node {node} of run {run} is being joined")
        self.claims[node] = now
        return Slot(run=run, node=node)

    def _free(self, alive: set[int], now: float) -> list[int]:
        """Slots no node holds: none alive there, no recent claim."""
        return [
            i
            for i in self.slots
            if i not in alive and now - self.claims.get(i, -CLAIM_S) >= CLAIM_S
        ]

    def arrived(self, node: int) -> None:
        """The node's liveliness token is up: its claim is fulfilled."""
        self.claims.pop(node, None)
