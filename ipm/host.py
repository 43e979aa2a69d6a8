"""Hosting iPkts on a node: arrival and exchange, hello/hello-reply discovery, migration.

On arrival the iPkt's program decides the exchange: a fitter payload is offered
to the host as its next challenger, otherwise the iPkt picks up the host's champion. After
each complete host iteration the iPkt picks up the champion if the host now beats what it
carries, and asks its program whether to move. To move, the host broadcasts one small hello
(one per round, for all iPkts ready to leave; only hosts send hellos), collects replies until
`hello_timeout`, and each ready iPkt's program chooses its next host among the repliers.
With no reply the iPkts wait for the next iteration and try again. See docs/architecture.md
("iPkts") and docs/interpretations.md ("iPkts").
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import msgspec
import numpy as np

from tartarus_py.core.actions import Action, Broadcast, Schedule, Send
from tartarus_py.ipm.ipkt import IPkt
from tartarus_py.ipm.messages import Hello, HelloReply, Migrate
from tartarus_py.ipm.registry import ProgramRegistry, Untrusted
from tartarus_py.ipm.sharing import ChampionSharing

__all__ = ["max_hops", "HelloTimeout", "IPktHost", "Resident", "answer_hello"]


def answer_hello(src: int, msg: Any) -> list[Action] | None:
    """Any node answers a hello; None if `msg` is not one."""
    if type(msg) is Hello:
        return [Send(dst=src, msg=HelloReply(seq=msg.seq))]
    return None


@dataclass
class Resident:
    ipkt: IPkt
    code: Any
    dwell: int = 0


@dataclass(frozen=True, slots=True)
class HelloTimeout:
    seq: int


def max_hops(iterations: int) -> int:
    """The most hops an honest iPkt makes in a run of `iterations` (it leaves a host at most
    once per iteration of it, and iterations may run 2x late): a longer path is forged."""
    return 4 * iterations + 16


class IPktHost:
    """The iPkts a node holds and the hello round that moves them on."""

    def __init__(
        self,
        node_id: int,
        learner: Any,
        registry: ProgramRegistry,
        rng: np.random.Generator,
        *,
        program_params: dict[str, float],
        hello_timeout: float,
        sharing: Any = None,
        first_hosts: Sequence[int] | None = None,
        nodes: int | None = None,
        max_hops: int | None = None,
    ) -> None:
        self.id = node_id
        # Conservation (docs/zenoh.md, "The insider"): the run's iPkt ids are 0..x-1, id k
        # starts at first_hosts[k] (both fixed by the signed spec), no host holds an id twice,
        # and `visited` is the iPkt's path: from its first host, through the sender, to us.
        self.first_hosts = tuple(first_hosts) if first_hosts is not None else None
        self.nodes = nodes
        self.max_hops = max_hops  # an iPkt moves at most once per host iteration
        self.learner = learner
        self.sharing = sharing if sharing is not None else ChampionSharing(learner)
        self.registry = registry
        self.rng = rng
        self.params = program_params
        self.hello_timeout = hello_timeout
        self.residents: list[Resident] = []
        self.seq = 0
        self.awaiting: int | None = None
        self.replies: set[int] = set()
        self.hellos = 0
        # Replies that came after their round closed: 0 in the sim backend (latency is far
        # under --hello-timeout); on zenoh, a machine too loaded to answer in time.
        self.late_replies = 0
        self.migrations = 0
        self.launched = 0
        self._leaving: dict[int, int] = {}  # iPkt id -> dwell when it left (to restore on failure)

    @property
    def hosted(self) -> int:
        return len(self.residents)

    @property
    def hosted_ids(self) -> tuple[int, ...]:
        """The ids of the iPkts it holds (an observer shows where each one is)."""
        return tuple(r.ipkt.id for r in self.residents)

    def ledger(self) -> dict[str, int]:
        """What its report says of iPkts, for the conservation check (experiments/rows.py,
        `hop_problems`): launched here, held now, and the hops of those held."""
        return {
            "ipkts_launched": self.launched,
            "ipkts_held": len(self.residents),
            "hops_held": sum(r.ipkt.hops for r in self.residents),
        }

    # --- the events of a hosting node --------------------------------------------------------

    def on_message(self, src: int, msg: Any, rejected: Counter[str]) -> list[Action] | None:
        """Handle an iPkt protocol message (None if `msg` is not one). An iPkt whose program is
        not trusted, or whose payload does not fit the host's learner, is counted in
        `rejected` and dropped."""
        kind = type(msg)
        if kind is Hello:
            return answer_hello(src, msg)
        if kind is HelloReply:
            self.on_reply(src, msg.seq)
            return []
        if kind is Migrate:
            refused = self.refusal(src, msg.ipkt)
            if refused is not None:
                rejected[refused] += 1
            elif not self.arrive(msg.ipkt):
                rejected["untrusted"] += 1
            return []
        return None

    def foreign(self, src: int, ipkt: IPkt) -> str | None:
        """Why `ipkt`, migrating here from `src`, is not one of the run's (the refusal's
        counter), or None. Without `first_hosts` (a host built without a run) only a
        duplicate is refused."""
        if any(r.ipkt.id == ipkt.id for r in self.residents):
            return "ipkt-duplicate"
        if self.first_hosts is None:
            return None
        if ipkt.id >= len(self.first_hosts):
            return "ipkt-id"
        v = ipkt.visited
        if (
            len(v) != ipkt.hops + 1
            or (self.max_hops is not None and ipkt.hops > self.max_hops)
            or v[0] != self.first_hosts[ipkt.id]
            or v[-1] != self.id
            or len(v) < 2
            or v[-2] != src
            or (self.nodes is not None and max(v) >= self.nodes)
        ):
            return "ipkt-visited"
        return None

    def refusal(self, src: int, ipkt: IPkt) -> str | None:
        """Why this host refuses `ipkt` from `src` (its counter), or None: not one of the
        run's (`foreign`), a payload that does not fit its learner, or untrusted code."""
        why = self.foreign(src, ipkt)
        if why is None and not self.sharing.accepts(ipkt.payload):
            why = "payload"
        if why is None:
            try:
                self.registry.load(ipkt.program)  # verified and compiled once per digest
            except Untrusted:
                why = "untrusted"
        return why

    def door(self, env: Any) -> str | None:
        """Why a data frame's iPkt is refused (`refusal`), or None: a zenoh node asks before
        the frame counts as received (backends/zenoh/links.py), so a forgery is refused and
        counted, never received."""
        msg = env.msg
        return self.refusal(env.src, msg.ipkt) if type(msg) is Migrate else None

    def on_timer(self, event: Any) -> list[Action]:
        if type(event) is HelloTimeout:
            return self.on_timeout(event)
        return []

    def send_failed(self, msg: Any) -> None:
        if type(msg) is Migrate:
            self.on_send_failed(msg)

    # --- the protocol ------------------------------------------------------------------------

    def launch(self, ipkt_id: int, policy: str, now: float) -> bool:
        """Create an iPkt here, carrying the host's champion (False: nothing to carry yet)."""
        payload = self.sharing.carried(None)
        if payload is None:
            return False
        ipkt = IPkt(
            id=ipkt_id,
            program=self.registry.program(policy),
            payload=payload,
            visited=[self.id],
            hops=0,
            born=now,
        )
        self.residents.append(Resident(ipkt, self.registry.load(ipkt.program)))
        self.launched += 1
        return True

    def arrive(self, ipkt: IPkt) -> bool:
        """An iPkt migrated here: verify its program (False: refused), then run its exchange."""
        try:
            code = self.registry.load(ipkt.program)
        except Untrusted:
            return False
        share = self.sharing
        if code.exchange(ipkt.payload.fitness, share.host_fitness(ipkt.payload)) == "offer":
            share.offer(ipkt.payload, ipkt.visited[-2] if len(ipkt.visited) > 1 else -1)
        else:
            ipkt = msgspec.structs.replace(ipkt, payload=share.carried(ipkt.payload))
        # The host's iteration under way does not count towards the dwell: the offer is
        # evaluated in the next one, and the iPkt leaves after that (docs/interpretations.md,
        # "Offer timing").
        self.residents.append(Resident(ipkt, code, dwell=-1))
        return True

    def after_iteration(self) -> list[Action]:
        """The host evaluated once: update payloads and dwell, start a hello round if needed."""
        share = self.sharing
        ready = False
        for r in self.residents:
            if share.host_fitness(r.ipkt.payload) > r.ipkt.payload.fitness:
                r.ipkt = msgspec.structs.replace(r.ipkt, payload=share.carried(r.ipkt.payload))
            r.dwell += 1
            ready = ready or bool(r.code.ready(r.dwell, r.ipkt.payload.fitness, self.params))
        if not ready or self.awaiting is not None:
            return []
        self.seq += 1
        self.awaiting = self.seq
        self.replies = set()
        self.hellos += 1
        return [
            Broadcast(msg=Hello(seq=self.seq)),
            Schedule(delay=self.hello_timeout, event=HelloTimeout(self.seq)),
        ]

    def on_reply(self, src: int, seq: int) -> None:
        if seq == self.awaiting:
            self.replies.add(src)
        elif 0 < seq <= self.seq:  # a round of ours, closed (a seq never sent is not counted)
            self.late_replies += 1

    def on_timeout(self, event: HelloTimeout) -> list[Action]:
        """The reply window closed: every ready iPkt migrates to the neighbour its program picks."""
        if event.seq != self.awaiting:
            return []
        self.awaiting = None
        candidates = sorted(self.replies)
        if not candidates:
            return []  # isolated: wait and retry after the next iteration
        actions: list[Action] = []
        staying = []
        for r in self.residents:
            if not r.code.ready(r.dwell, r.ipkt.payload.fitness, self.params):
                staying.append(r)
                continue
            target = int(r.code.choose(r.ipkt.visited, candidates, self.rng))
            if target not in candidates:  # a program must pick a replier; treat as staying
                staying.append(r)
                continue
            moved = msgspec.structs.replace(
                r.ipkt, visited=[*r.ipkt.visited, target], hops=r.ipkt.hops + 1
            )
            self.migrations += 1
            self._leaving[moved.id] = r.dwell
            actions.append(Send(dst=target, msg=Migrate(ipkt=moved)))
        self.residents = staying
        return actions

    def on_send_failed(self, msg: Migrate) -> None:
        """The link to the chosen host vanished before the migration: keep the iPkt and retry."""
        ipkt = msg.ipkt
        back = msgspec.structs.replace(ipkt, visited=ipkt.visited[:-1], hops=ipkt.hops - 1)
        self.migrations -= 1
        dwell = self._leaving.pop(ipkt.id, 0)
        self.residents.append(Resident(back, self.registry.load(back.program), dwell=dwell))
