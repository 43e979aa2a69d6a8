"""What a run's trace holds, and the recorder that collects it (docs/traces.md).

A `Recorder` is sans-I/O: the interpreter calls it at every transmission and every receive,
a backend when a node's solved state changes, a robot's trainer after every control step. It
keeps plain column lists; `part()` gives them as a `TracePart`. A zenoh node sends its part
inside its final report (compressed, `pack`/`unpack`: msgpack against this schema, never a
pickle); the controller adds the topology epochs and solved events it saw, and the trace file
is written from the merged parts (tartarus_py/results/tracefile.py).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Annotated, Any

import msgspec
import numpy as np

__all__ = [
    "FORMAT",
    "PACKED_MAX",
    "VERSION",
    "Recorder",
    "RunTrace",
    "TracePart",
    "merge",
    "pack",
    "unpack",
]

FORMAT = "tartarus-trace"
VERSION = 1
"""The trace format's version: a reader refuses another (docs/traces.md, "Versions")."""

PACKED_MAX = 64 << 20
"""The largest part a controller unpacks (64 MiB): a bigger one is refused, not inflated."""

_Ids = list[Annotated[int, msgspec.Meta(ge=-1, le=2**31 - 1)]]  # an int32 each
_Floats = list[float]

# Column groups: every column of a group has one entry per event of that group.
GROUPS: dict[str, tuple[str, ...]] = {
    # one transmission: when, who sent, the kind's index in `kinds`, receivers addressed,
    # whether it was a broadcast (1) or a unicast (0)
    "send": ("send_t", "send_src", "send_kind", "send_fanout", "send_bcast"),
    # one frame handed to a receiver
    "recv": ("recv_t", "recv_node", "recv_src", "recv_kind"),
    # one iPkt migration: when it left, which iPkt, from, to, the topology epoch it was sent in
    "hop": ("hop_t", "hop_ipkt", "hop_src", "hop_dst", "hop_epoch"),
    # a node's solved state changed
    "solved": ("solved_t", "solved_node", "solved_state"),
    # a robot after one control step: pose (m, rad), antibody in control (-1: none), light,
    # the puck it carries (-1: none)
    "pose": (
        "pose_t",
        "pose_node",
        "pose_x",
        "pose_y",
        "pose_th",
        "pose_ab",
        "pose_light",
        "pose_hold",
    ),  # fmt: skip
    # a puck's position whenever it moved (and every puck at the first step), in its robot's
    # arena; `puck_step` is the index of that robot's pose row of the same step
    "puck": ("puck_step", "puck_node", "puck_i", "puck_x", "puck_y"),
}
# The range of each integer column: a number, or "node" (0..n-1), "kind" (0..kinds-1).
RANGES: dict[str, tuple[int, int | str]] = {
    "send_src": (0, "node"), "send_kind": (0, "kind"), "send_fanout": (0, 2**31 - 1),
    "send_bcast": (0, 1), "recv_node": (0, "node"), "recv_src": (0, "node"),
    "recv_kind": (0, "kind"), "hop_ipkt": (0, 2**31 - 1), "hop_src": (0, "node"),
    "hop_dst": (0, "node"), "hop_epoch": (0, 2**31 - 1), "solved_node": (0, "node"),
    "solved_state": (0, 1), "pose_node": (0, "node"), "pose_ab": (-1, 2**31 - 1),
    "pose_light": (0, 1), "pose_hold": (-1, 2**15 - 1), "puck_step": (0, 2**31 - 1),
    "puck_node": (0, "node"), "puck_i": (0, 2**15 - 1),
}  # fmt: skip
FLOAT_COLUMNS = frozenset(
    (
        "send_t",
        "recv_t",
        "hop_t",
        "solved_t",
        "pose_t",
        "pose_x",
        "pose_y",
        "pose_th",
        "puck_x",
        "puck_y",
    )  # fmt: skip
)


def out_of_range(cols: Any, nodes: int, kinds: int) -> str | None:
    """The first column of `cols` (name -> sequence) holding a value outside its range (a
    float that is not finite, an id that is no node of `nodes`, a kind not among `kinds`),
    or None: a trace from a network or a file is checked before anything draws it."""
    for name, (lo, hi) in RANGES.items():
        values = np.asarray(cols[name], dtype=np.int64)
        top = nodes - 1 if hi == "node" else kinds - 1 if hi == "kind" else hi
        if len(values) and (values.min() < lo or values.max() > top):
            return name
    for name in FLOAT_COLUMNS:
        values = np.asarray(cols[name], dtype=np.float64)
        if len(values) and not np.isfinite(values).all():
            return name
    return None


class TracePart(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One recorder's events, column by column (see GROUPS)."""

    send_t: _Floats = []
    send_src: _Ids = []
    send_kind: _Ids = []
    send_fanout: _Ids = []
    send_bcast: _Ids = []
    recv_t: _Floats = []
    recv_node: _Ids = []
    recv_src: _Ids = []
    recv_kind: _Ids = []
    hop_t: _Floats = []
    hop_ipkt: _Ids = []
    hop_src: _Ids = []
    hop_dst: _Ids = []
    hop_epoch: _Ids = []
    solved_t: _Floats = []
    solved_node: _Ids = []
    solved_state: _Ids = []
    pose_t: _Floats = []
    pose_node: _Ids = []
    pose_x: _Floats = []
    pose_y: _Floats = []
    pose_th: _Floats = []
    pose_ab: _Ids = []
    pose_light: _Ids = []
    pose_hold: _Ids = []
    puck_step: _Ids = []
    puck_node: _Ids = []
    puck_i: _Ids = []
    puck_x: _Floats = []
    puck_y: _Floats = []

    def check(self) -> None:
        """Raise ValueError if the columns of a group differ in length (a forged part)."""
        for group, cols in GROUPS.items():
            lengths = {len(getattr(self, c)) for c in cols}
            if len(lengths) > 1:
                raise ValueError(f"trace part: the {group} columns differ in length")


@dataclass
class RunTrace:
    """A run's whole trace as its backend gives it back: every node's events, and the
    topology epochs (epoch k's adjacency lists at `epochs[k]`, from its start time)."""

    part: TracePart
    epochs: list[tuple[float, list[tuple[int, ...]]]] = field(default_factory=list)
    lost: list[int] = field(default_factory=list)  # nodes whose part never came (zenoh)


class Recorder:
    """Collects trace events of the nodes it is given events of. `kinds`: the wire's
    accounting kinds, in order (a kind is stored as its index). An event is one tuple
    appended to its group's list (the hooks run at every send and receive of a run); `part()`
    turns the rows into columns."""

    def __init__(self, kinds: tuple[str, ...]) -> None:
        self.kinds = kinds
        self._kind = {k: i for i, k in enumerate(kinds)}
        self._type_kind: dict[type, int] = {}
        self._carriers: set[type] = set()
        self.rows: dict[str, list[tuple]] = {g: [] for g in GROUPS}
        self._send = self.rows["send"].append
        self._recvs = self.rows["recv"].extend
        self._hop = self.rows["hop"].append
        self._pucks: dict[int, list[tuple[float, float]]] = {}  # node -> last puck positions
        self._steps: dict[int, int] = {}  # node -> pose rows so far
        self.epochs: list[tuple[float, list[tuple[int, ...]]]] = []

    def epoch(self, start: float, adj: list[tuple[int, ...]]) -> None:
        """A topology epoch begins at `start`: every node's neighbours."""
        self.epochs.append((start, [tuple(a) for a in adj]))

    # --- the interpreter's hooks (core/interpreter.py) ----------------------------------------

    def sent(
        self, now: float, src: int, dsts: tuple[int, ...], msg: Any, epoch: int, broadcast: bool
    ) -> None:
        t = type(msg)
        k = self._type_kind.get(t)
        if k is None:
            k = self._learn(t)
        self._send((now, src, k, len(dsts), 1 if broadcast else 0))
        if t in self._carriers and dsts:
            self._hop((now, msg.ipkt.id, src, dsts[0], epoch))

    def _learn(self, t: type) -> int:
        """A message type's kind index, and whether it carries an iPkt (a migration,
        ipm/messages.py): looked up once per type (a getattr that fails costs a raise)."""
        k = self._type_kind[t] = self._kind[t.kind]
        if "ipkt" in getattr(t, "__struct_fields__", ()):
            self._carriers.add(t)
        return k

    def received(self, now: float, dsts: tuple[int, ...], src: int, kind: str) -> None:
        k = self._kind[kind]
        self._recvs([(now, d, src, k) for d in dsts])

    # --- a backend's and a trainer's --------------------------------------------------------

    def solved(self, now: float, node: int, state: bool) -> None:
        self.rows["solved"].append((now, node, int(state)))

    def pose(
        self,
        now: float,
        node: int,
        pose: tuple[float, float, float],
        antibody: int,
        light: bool,
        holding: int,
        pucks: list[tuple[float, float]] | None = None,
    ) -> None:
        """A robot after a control step; `pucks` (its arena's, in order): each one that moved
        since the last step is recorded."""
        x, y, th = pose
        self.rows["pose"].append(
            (now, node, round(x, 4), round(y, 4), round(th, 4), antibody, int(light), holding)
        )
        step = self._steps[node] = self._steps.get(node, -1) + 1
        if pucks is None:
            return
        last = self._pucks.get(node)
        add = self.rows["puck"].append
        for i, (px, py) in enumerate(pucks):
            if last is None or i >= len(last) or last[i] != (px, py):
                add((step, node, i, round(px, 4), round(py, 4)))
        self._pucks[node] = list(pucks)

    def part(self) -> TracePart:
        cols: dict[str, Any] = {}
        for group, names in GROUPS.items():
            columns = list(zip(*self.rows[group], strict=True)) or [()] * len(names)
            cols.update(zip(names, columns, strict=True))  # rows to columns, at C speed
        return TracePart(**cols)


def merge(parts: list[TracePart]) -> TracePart:
    """One part holding every event of `parts`, each group sorted (stably) by its first
    column: the time, or for pucks the robot's step."""
    cols: dict[str, list] = {}
    for names in GROUPS.values():
        rows = [r for p in parts for r in zip(*(getattr(p, c) for c in names), strict=True)]
        rows.sort(key=lambda r: r[0])
        for j, c in enumerate(names):
            cols[c] = [r[j] for r in rows]
    return TracePart(**cols)


def pack(part: TracePart) -> bytes:
    """A part as compressed msgpack, for a node's report."""
    return zlib.compress(msgspec.msgpack.encode(part), 6)


def unpack(blob: bytes) -> TracePart:
    """The part `pack` made, checked against the schema; ValueError for anything else (too
    big once inflated, not zlib, not a part)."""
    try:
        z = zlib.decompressobj()
        raw = z.decompress(blob, PACKED_MAX)
        if z.unconsumed_tail or not z.eof:
            raise ValueError("trace part: larger than 64 MiB or truncated")
        part = msgspec.msgpack.decode(raw, type=TracePart)
    except (zlib.error, msgspec.DecodeError) as exc:
        raise ValueError(f"trace part: {exc}") from None
    part.check()
    return part
