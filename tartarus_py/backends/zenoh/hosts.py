"""Swarms across hosts: the host agents a controller places nodes on (docs/zenoh.md, "Swarms
across hosts").

A host agent (`tartarus host --connect ENDPOINT --slots K`, hostagent.py) offers K slots,
under its name, every OFFER_S on `tartarus/host/<name>/offer`: its offer is its heartbeat.
A controller started with `--hosts M` takes the first M names it hears (`HostPool.on_offer`)
and tells each it is taken, again at each of its offers (the controller's heartbeat to it); it
releases them when it ends. An agent whose controller is silent for 2 × HOST_GRACE_S while
it runs no node frees itself. Before each run it places the run's nodes on them (`place`, in
proportion to their slots), and it tells each host which nodes of which run to start
(`Assign`). A host then starts them from its own forkserver, connected to its own router,
and ends them by PID. A second agent under a name already taken, or a host beyond the M, is
refused with a one-line reason, which the agent prints before it exits. A taken host that
falls silent is gone (`HostPool.gone`): the run records its nodes dead and completes.

Frames carry their sender (an agent's random id, or the controller's) and a number, and are
replay-checked. Each host's frames, both ways, are signed with that host's own key
(`host_key`): with node accounts, derived from the node master password, which the controller
and the host agents hold and a robot does not; so a robot (a node account with the swarm key)
can neither offer under a host's name nor give a host orders, whichever router it reaches.
Without node accounts there is no identity to bind, and the key is the swarm key's.
"""

from __future__ import annotations

import hmac
import itertools
import re
import secrets
import time
from collections import Counter
from typing import Annotated, Any

import msgspec

from tartarus_py.backends.zenoh.control import protocol_refusal
from tartarus_py.backends.zenoh.liveness import GONE_GRACE_S, RELATIVE, usual
from tartarus_py.core.codec import Codec, Rejected

__all__ = [
    "HOST_GRACE_S",
    "OFFER_S",
    "Assign",
    "HostPool",
    "Offer",
    "Refuse",
    "Release",
    "Taken",
    "host_codec",
    "host_key",
    "offer_key",
    "to_agent_key",
    "valid_host_name",
]

OFFER_S = 0.5  # a host agent offers (and so beats) this often
FUTURE_US = 300 * 10**6  # a frame number may be ahead of our clock by 5 minutes of skew
HOST_GRACE_S = 3.0  # a taken host silent this long, and longer than its peers, is gone
_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_Text = Annotated[str, msgspec.Meta(max_length=200)]
_Agent = Annotated[str, msgspec.Meta(min_length=1, max_length=64)]


def valid_host_name(name: str) -> bool:
    """Host names go inside key expressions: letters, digits, '.', '_', '-'."""
    return bool(_NAME.match(name))


def offer_key(name: str) -> str:
    return f"tartarus/host/{name}/offer"


def to_agent_key(name: str, agent: str) -> str:
    """Where the controller speaks to one agent of host `name`."""
    return f"tartarus/host/{name}/{agent}"


class Offer(msgspec.Struct, frozen=True, tag="offer", forbid_unknown_fields=True):
    """A host agent's slots (its heartbeat); `taken_by`: the controller that took it, or ''."""

    name: _Text
    slots: Annotated[int, msgspec.Meta(ge=1, le=100_000)]
    taken_by: _Text = ""
    protocol: Annotated[int, msgspec.Meta(ge=0, le=2**31)] = 0  # control.PROTOCOL; 0: before


class Taken(msgspec.Struct, frozen=True, tag="taken", forbid_unknown_fields=True):
    """The controller `controller` takes this host for its runs."""

    controller: _Text


class Assign(msgspec.Struct, frozen=True, tag="assign", forbid_unknown_fields=True):
    """Start nodes `nodes` of run `run`, `per_process` of them in each process."""

    run: _Text
    nodes: list[Annotated[int, msgspec.Meta(ge=0, le=2**31)]]
    per_process: Annotated[int, msgspec.Meta(ge=1, le=1000)] = 1


class Release(msgspec.Struct, frozen=True, tag="release", forbid_unknown_fields=True):
    """The controller is done with this host: it may offer itself to another."""


class Refuse(msgspec.Struct, frozen=True, tag="refuse", forbid_unknown_fields=True):
    """This agent is not taken, and why (one line)."""

    why: _Text


class HostFrame(msgspec.Struct, frozen=True, forbid_unknown_fields=True, array_like=True):
    src: _Agent
    seq: Annotated[int, msgspec.Meta(ge=1, le=2**62)]
    msg: Offer | Taken | Assign | Release | Refuse


SENDERS = 64  # senders a host's frames are kept apart for: beyond, refused as host-senders
NAMES = 64  # host names a controller answers beyond the ones it takes (host-names beyond)


def host_key(swarm_key: bytes, name: str, master: str = "") -> bytes:
    """The key host `name`'s frames are signed with: bound to the host by the node master
    password when there is one (node accounts), else the swarm key itself."""
    if not master:
        return swarm_key
    return hmac.digest(master.encode(), b"tartarus host\0" + swarm_key + name.encode(), "sha256")


def host_codec(swarm_key: bytes, name: str, master: str = "") -> Codec:
    return Codec(host_key(swarm_key, name, master), HostFrame, channel=f"host/{name}".encode())


class Signer:
    """One sender's frames of host `name`: sealed with its id and number, opened with replay
    checks."""

    def __init__(self, swarm_key: bytes, me: str, name: str, master: str = "") -> None:
        self.codec = host_codec(swarm_key, name, master)
        self.me = me
        self._seq = itertools.count(time.time_ns() // 1000)  # as control.py: restarts differ
        self._top: dict[str, int] = {}

    def seal(self, msg: Any) -> bytes:
        return self.codec.seal(HostFrame(self.me, next(self._seq), msg))

    def open(self, frame: bytes, rejected: Counter[str]) -> HostFrame | None:
        try:
            f = self.codec.decode(frame)
        except Rejected as exc:
            rejected["host-" + exc.reason] += 1
            return None
        # Numbers count microseconds from the sender's start (time_ns // 1000, one per frame):
        # one far ahead of our clock is forged, and would deafen us to that sender for good.
        if f.seq > time.time_ns() // 1000 + FUTURE_US:
            rejected["host-future"] += 1
            return None
        if f.src not in self._top and len(self._top) >= SENDERS:
            rejected["host-senders"] += 1  # a signed flood of made-up sender ids: bounded
            return None
        # Offers and orders are few and in order per sender: a strictly rising number.
        if f.seq <= self._top.get(f.src, 0):
            rejected["host-replay"] += 1
            return None
        self._top[f.src] = f.seq
        return f


class HostPool:
    """A controller's hosts: the first `wanted` names heard, each with its agent and slots."""

    def __init__(self, swarm_key: bytes, wanted: int, master: str = "") -> None:
        self.me = "controller-" + secrets.token_hex(6)
        self.key, self.master = swarm_key, master
        self.signers: dict[str, Signer] = {}  # host name -> the frames to and from it
        self.wanted = wanted
        self.hosts: dict[str, tuple[str, int]] = {}  # name -> (agent, slots), in order taken
        self.heard: dict[str, float] = {}  # name -> monotonic time of its last offer
        self.rejected: Counter[str] = Counter()

    def signer(self, name: str) -> Signer | None:
        """Host `name`'s signer; None past NAMES names not taken (a flood of made-up names)."""
        if name not in self.signers:
            if len(self.signers) >= self.wanted + NAMES:
                self.rejected["host-names"] += 1
                return None
            self.signers[name] = Signer(self.key, self.me, name, self.master)
        return self.signers[name]

    def seal(self, key: str, msg: Any) -> bytes:
        """`msg` signed for the agent at `key` (to_agent_key), with its host's key."""
        signer = self.signer(key.split("/")[2])
        assert signer is not None  # answers go only to names whose frame was opened
        return signer.seal(msg)

    def on_offer(self, key: str, frame: bytes, now: float) -> list[tuple[str, Any]]:
        """Handle one offer frame put on `key` (tartarus/host/<name>/offer): the (key,
        message) answers to send."""
        parts = key.split("/")
        if len(parts) != 4 or not valid_host_name(parts[2]):
            self.rejected["host-key"] += 1
            return []
        signer = self.signer(parts[2])
        f = None if signer is None else signer.open(frame, self.rejected)
        if f is None or not isinstance(f.msg, Offer):
            return []
        if f.msg.name != parts[2]:  # signed for another host's key
            self.rejected["host-name"] += 1
            return []
        name, agent = f.msg.name, f.src
        back = to_agent_key(name, agent)
        if name in self.hosts:
            if self.hosts[name][0] == agent:
                self.heard[name] = now
                return [(back, Taken(controller=self.me))]  # still ours: the agent hears us
            if f.msg.taken_by:  # another controller's host under the same name: not ours
                return []
            return [(back, Refuse(why=f"host name {name!r} is already taken by another agent"))]
        if f.msg.taken_by and f.msg.taken_by != self.me:
            return []  # another controller's
        if len(self.hosts) >= self.wanted:
            return [(back, Refuse(why=f"the run already has its {self.wanted} hosts"))]
        wrong = protocol_refusal(f.msg.protocol, f"host {name!r}")
        if wrong:
            return [(back, Refuse(why=wrong))]
        self.hosts[name] = (agent, f.msg.slots)
        self.heard[name] = now
        return [(back, Taken(controller=self.me))]

    def complete(self) -> bool:
        return len(self.hosts) >= self.wanted

    def place(self, nodes: int) -> dict[str, list[int]]:
        """Nodes 0..nodes-1 on the hosts, in proportion to their slots and never beyond them
        (largest remainders; a host's nodes are consecutive ids). More nodes than slots is
        an error."""
        slots = sum(s for _, s in self.hosts.values())
        if nodes > slots:
            raise ValueError(f"{nodes} nodes do not fit the hosts' {slots} slots")
        names = list(self.hosts)
        share = [nodes * self.hosts[n][1] / slots for n in names]
        count = [int(x) for x in share]  # floor(share) <= slots, as share <= slots
        by_remainder = sorted(range(len(names)), key=lambda k: (count[k] - share[k], k))
        for k in by_remainder[: nodes - sum(count)]:
            count[k] += 1  # share < slots here, so floor + 1 <= slots
        out: dict[str, list[int]] = {}
        start = 0
        for name, c in zip(names, count, strict=True):
            out[name] = list(range(start, start + c))
            start += c
        return out

    def gone(self, now: float) -> list[str]:
        """Taken hosts silent for HOST_GRACE_S and RELATIVE times longer than most of the
        other hosts (their PEERS quantile), or for GONE_GRACE_S whatever the others do.

        A loaded machine or router delays every agent's offers, and a fixed bound then gives
        up on every host at once, and on all their nodes. Judged against its peers, as nodes
        are (liveness.py), a killed host among live ones still goes after HOST_GRACE_S; a
        lone host, or hosts all late together, after GONE_GRACE_S."""
        silence = {n: now - self.heard.get(n, now) for n in self.hosts}
        out = []
        for name, quiet in silence.items():
            if quiet <= HOST_GRACE_S:
                continue
            peers = [q for n, q in silence.items() if n != name]
            typical = usual(peers) if peers else quiet
            if quiet > RELATIVE * typical or quiet > GONE_GRACE_S:
                out.append(name)
        return out

    def release(self) -> list[tuple[str, Any]]:
        """Every host let go (the controller ends)."""
        return [(self.agent_key(n), Release()) for n in self.hosts]

    def agent_key(self, name: str) -> str:
        return to_agent_key(name, self.hosts[name][0])
