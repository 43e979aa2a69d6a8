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
from collections.abc import Collection
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.control import (
    CONTROLLER,
    JOINER,
    PROTOCOL,
    ControlEnvelope,
    Join,
    Refused,
    Slot,
    Spec,
    join_codec,
    protocol_refusal,
    spec_codec,
)
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import ZenohError
from tartarus_py.core.codec import Codec, Rejected

__all__ = [
    "CLAIM_S",
    "MAX_REJOINS",
    "JoinSlots",
    "ask",
    "binds_ids",
    "claim_id",
    "fetch_spec",
    "find_run",
    "serve_join",
]

CLAIM_S = 15.0  # a claim not followed by the node's readiness is released after this
MAX_REJOINS = 3  # times one id may come back to a run under way


def ask(session: Any, key: str, payload: bytes | None, timeout: float) -> list[bytes]:
    """Every reply to a query on `key`, as bytes. Every queryable is asked and no reply is
    consolidated away: zenoh's default keeps one reply per key, the latest, so a forged
    answer sent after the controller's would replace it (docs/zenoh.md, "Frames and
    identities"). The caller keeps the replies the controller signed."""
    replies = session.get(
        key,
        payload=payload,
        timeout=timeout,
        target=zenoh.QueryTarget.ALL,
        consolidation=zenoh.ConsolidationMode.NONE,
    )
    return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]


def _signed(codec: Codec, frames: list[bytes], rejected: Counter[str]) -> list[Any]:
    """The messages of the frames the controller signed with `codec`; the others counted."""
    out = []
    for frame in frames:
        try:
            env = codec.decode(frame)
        except Rejected as exc:
            rejected["control-" + exc.reason] += 1
            continue
        if env.src != CONTROLLER:
            rejected["control-source"] += 1
            continue
        out.append(env.msg)
    return out


def _join(swarm_key: bytes, session: Any, key: str, msg: Join, timeout: float, rejected: Any):
    codec = join_codec(swarm_key)
    payload = codec.seal(ControlEnvelope(JOINER, 1, msg))
    return _signed(codec, ask(session, key, payload, timeout), rejected)


def find_run(
    session: Any, swarm_key: bytes, endpoint: str, rejected: Counter[str], wait: float = 0.0
) -> str:
    """The one run at the router that waits for nodes to join; asked again every second for
    `wait` seconds, so a robot started before its run's controller finds the run."""
    deadline = time.monotonic() + wait
    while True:
        probe = Join(node=-1, claim=False, protocol=PROTOCOL)
        answers = _join(swarm_key, session, Keys.JOIN_ALL, probe, 5.0, rejected)
        runs = sorted({m.run for m in answers if isinstance(m, Slot)})
        if runs or time.monotonic() >= deadline:
            break
        time.sleep(min(1.0, max(0.0, deadline - time.monotonic())))
    if not runs:
        raise ZenohError(
            f"no run at {endpoint} waits for nodes to join (or the swarm key is not its "
            f"controller's){f' after {wait:g} s' if wait else ''}"
        )
    if len(runs) > 1:
        raise ZenohError(f"several runs wait for nodes ({', '.join(runs)}): give --run")
    return runs[0]


def claim_id(session: Any, swarm_key: bytes, keys: Keys, want: int, rejected: Counter[str]) -> Slot:
    """The slot the controller grants (`want`, or any free id for -1): its id, and whether
    the run is under way (`late`); refusals are errors."""
    claim = Join(node=want, claim=True, protocol=PROTOCOL)
    key = keys.join_as(want) if want >= 0 else keys.join
    for m in _join(swarm_key, session, key, claim, 10.0, rejected):
        if isinstance(m, Slot) and m.node >= 0 and m.run == keys.run:
            return m
        if isinstance(m, Refused):
            raise ZenohError(m.reason)
    raise ZenohError(f"the controller of run {keys.run} did not answer the join")


def fetch_spec(
    session: Any,
    swarm_key: bytes,
    keys: Keys,
    endpoint: str,
    timeout: float,
    max_skew: float = 0.0,
) -> Spec:
    """The run's spec, signed by its controller. With `max_skew` > 0, a node whose wall clock
    differs from the controller's by more than that is refused: nodes start at the
    controller's wall time t0, so skew is a phase error between robots (docs/zenoh.md)."""
    refused: Counter[str] = Counter()
    sent = time.time()
    frames = ask(session, keys.spec, None, timeout)
    got = time.time()
    for msg in _signed(spec_codec(swarm_key, keys.run), frames, refused):
        if not isinstance(msg, Spec):
            continue
        # The controller read its clock between `sent` and `got`: the skew is known to
        # within half the round trip, and only what exceeds that is held against us.
        skew = msg.clock - (sent + got) / 2
        if max_skew > 0 and msg.clock and abs(skew) - (got - sent) / 2 > max_skew:
            side = "behind" if skew > 0 else "ahead of"
            raise ZenohError(
                f"this machine's clock is {abs(skew):.3f} s {side} the controller's of run "
                f"{keys.run} (at most {max_skew:g} s apart, --max-clock-skew): synchronise "
                "it (NTP)"
            )
        return msg
    if refused["control-schema"]:
        # Signed with the swarm key (the MAC is checked first), yet not a spec this version
        # reads: the controller runs another tartarus-py.
        raise ZenohError(
            f"the spec of run {keys.run} does not decode here: its controller speaks another "
            f"protocol of tartarus-py than this node's {PROTOCOL}: install the controller's "
            "version of tartarus-py here"
        )
    if refused:
        raise ZenohError(
            f"the spec of run {keys.run} was refused: is the swarm key the controller's?"
        )
    raise ZenohError(f"no controller answers for run {keys.run} at {endpoint}")


class JoinSlots:
    """The controller's side: ids n-join..n-1 wait for nodes from elsewhere. Before go, any
    free one may be claimed; once the run is under way, only the id of a node that died or
    left (its robot lost its brick, say), at most MAX_REJOINS times, and not once its
    iterations are over (lives.py)."""

    def __init__(self, run: str, nodes: int, join: int) -> None:
        self.run, self.nodes = run, nodes
        self.slots = range(nodes - join, nodes)
        self.claims: dict[int, float] = {}  # slot -> when it was claimed
        self.rejoins: Counter[int] = Counter()  # slot -> rejoins granted
        self.rejoining: set[int] = set()  # slots claimed again under way, readiness awaited
        self.closed = self.over = False

    def close(self) -> None:
        """The run has started: from now on only the ids of dead nodes are taken."""
        self.closed = True

    def answer(self, m: Join, alive: set[int], dead: Collection[int] = ()) -> Any:
        """A Slot (granted, or -1 for a probe), a Refused, or None (a probe, nothing free).
        `alive`: the nodes whose readiness came; `dead`: those of them that died since."""
        run, now = self.run, time.monotonic()
        # A claim that lapsed (no readiness within CLAIM_S) no longer stands for a return.
        self.rejoining = {i for i in self.rejoining if now - self.claims.get(i, -CLAIM_S) < CLAIM_S}
        free = self._free(alive, dead, now)
        if not m.claim:
            return Slot(run=run, node=-1) if free else None
        wrong = protocol_refusal(m.protocol, f"node {m.node}" if m.node >= 0 else "the node")
        if wrong:
            return Refused(run=run, reason=wrong)
        if m.node >= self.nodes:
            reason = f"node {m.node} is not in run {run} (0..{self.nodes - 1})"
            return Refused(run=run, reason=reason)
        if m.node in alive and m.node not in dead:
            return Refused(run=run, reason=f"node {m.node} of run {run} is alive already")
        if self.over:
            return Refused(run=run, reason=f"run {run} is ending: it takes no more nodes")
        if self.closed and (not free if m.node < 0 else m.node not in dead):
            reason = f"run {run} has started: it takes no more nodes, only its dead back"
            return Refused(run=run, reason=reason)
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
            if self.closed and self.rejoins[node] >= MAX_REJOINS:
                reason = f"node {node} of run {run} has come back {MAX_REJOINS} times already"
                return Refused(run=run, reason=reason)
            if node not in free:
                return Refused(run=run, reason=f"node {node} of run {run} is being joined")
        self.claims[node] = now
        if self.closed:
            self.rejoins[node] += 1
        if node in dead:  # its node died or left: the one that claims it comes back
            self.rejoining.add(node)
        return Slot(run=run, node=node, late=self.closed)

    def _free(self, alive: set[int], dead: Collection[int], now: float) -> list[int]:
        """Slots no node holds (none alive there, no recent claim); under way, only those
        of dead nodes that may come back."""
        if self.over:
            return []
        return [
            i
            for i in self.slots
            if (i not in alive or i in dead)
            and now - self.claims.get(i, -CLAIM_S) >= CLAIM_S
            and (not self.closed or (i in dead and self.rejoins[i] < MAX_REJOINS))
        ]

    def arrived(self, node: int) -> bool:
        """The node's readiness came: its claim is fulfilled. True if it takes the place of
        a node that died or left (a return)."""
        self.claims.pop(node, None)
        if node in self.rejoining:
            self.rejoining.discard(node)
            return True
        return False


def binds_ids(launcher: Any) -> bool:
    """Whether a launcher's run binds a join's id to the account that asks: its own router
    with node accounts, or another router under an ACL with node accounts."""
    z = launcher.z
    return bool(launcher.accounts) or bool(z.connect and z.acl == "on" and z.node_password)


def serve_join(
    query: Any,
    key: str,
    codec: Codec,
    book: JoinSlots,
    alive: set[int],
    lock: Any,
    rejected: Counter[str],
    bound: bool = False,
    dead: Collection[int] = (),
) -> None:
    """The controller's answer on `key` (its run's join key) to a join query (on a zenoh
    thread: `book`, `alive` and `rejected` under `lock`); a query the swarm key did not sign
    is counted, not answered. With `bound` (node accounts: the router lets only node-<i> ask
    on `<key>/<i>`), a claim must come on its id's key: a claim's identity is the router
    account that made it, so an observer or another node cannot squat a slot."""
    asked = str(query.key_expr)
    try:
        payload = query.payload
        env = codec.decode(payload.to_bytes() if payload is not None else b"")
        if env.src != JOINER or not isinstance(env.msg, Join):
            raise Rejected("source")
        m = env.msg
        on_id = asked[len(key) + 1 :] if asked.startswith(key + "/") else None
        if on_id is not None and (not on_id.isdigit() or int(on_id) != m.node):
            raise Rejected("source")  # a claim for one id on another's key
    except Rejected as exc:
        with lock:
            rejected["join-" + exc.reason] += 1
        return
    if bound and m.claim and on_id is None:
        with lock:
            rejected["join-unbound"] += 1
        reason = f"run {book.run} binds ids to node accounts: log in as node-<id> and give --id"
        answer: Any = Refused(run=book.run, reason=reason)
    else:
        with lock:
            answer = book.answer(m, alive, dead)
    if answer is not None:
        query.reply(asked, codec.seal(ControlEnvelope(CONTROLLER, 1, answer)))
