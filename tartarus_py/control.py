"""Control messages of a zenoh run (launcher <-> node processes), as msgspec schemas.

They travel in the same HMAC frame as data messages (`Codec(key, ControlEnvelope)`), so a
forged `stop` or topology is refused like a forged iPkt.
"""

from __future__ import annotations

from typing import Annotated

import msgspec

from tartarus_py.config import RunSpec

__all__ = [
    "CONTROLLER",
    "Collect",
    "Control",
    "ControlEnvelope",
    "Epoch",
    "Epochs",
    "Go",
    "Quiesce",
    "Report",
    "Spec",
    "Status",
    "Stop",
]

CONTROLLER = 2**31  # the sender id of the launcher / topology controller

_Id = Annotated[int, msgspec.Meta(ge=0, le=2**31)]
_Count = Annotated[int, msgspec.Meta(ge=0)]


class Go(msgspec.Struct, frozen=True, tag="go", forbid_unknown_fields=True):
    """Start iterating at wall time t0 (time.time()), one iteration per `period` seconds."""

    t0: float
    period: Annotated[float, msgspec.Meta(gt=0)]


class Quiesce(msgspec.Struct, frozen=True, tag="quiesce", forbid_unknown_fields=True):
    """Stop iterating and sending; keep receiving what is in flight."""


class Collect(msgspec.Struct, frozen=True, tag="collect", forbid_unknown_fields=True):
    """Send your final counters (a Report on your report key)."""


class Stop(msgspec.Struct, frozen=True, tag="stop", forbid_unknown_fields=True):
    """Close the session and exit."""


class Epoch(msgspec.Struct, frozen=True, tag="epoch", forbid_unknown_fields=True):
    """Topology epoch `epoch`: adjacency lists of every node (it starts at epoch·R iterations)."""

    epoch: _Count
    adj: list[list[_Id]]


class Epochs(msgspec.Struct, frozen=True, tag="epochs", forbid_unknown_fields=True):
    """The controller's answer to a topology query: the epochs it has published."""

    epochs: list[Epoch]


class Status(msgspec.Struct, frozen=True, tag="status", forbid_unknown_fields=True):
    """A node's state changed: solved flag, iPkts hosted, cap reached; t in iterations."""

    node: _Id
    t: float
    solved: bool
    residents: _Count
    done: bool
    quiesced: bool = False


class Report(msgspec.Struct, frozen=True, tag="report", forbid_unknown_fields=True):
    """A node's final counters: per kind [sends, receives, bytes_sent, bytes_received]."""

    node: _Id
    by_kind: dict[str, list[_Count]]
    evaluations: _Count
    migrations: _Count
    hello_rounds: _Count
    undeliverable: _Count
    rejected: dict[str, _Count]
    cpu_s: Annotated[float, msgspec.Meta(ge=0)] = 0.0  # the node process's CPU time


class Spec(msgspec.Struct, frozen=True, tag="spec", forbid_unknown_fields=True):
    """The run a node belongs to: every node builds its own logic from it (and its id)."""

    spec: RunSpec


Control = Go | Quiesce | Collect | Stop | Epoch | Epochs | Status | Report | Spec


class ControlEnvelope(msgspec.Struct, frozen=True, forbid_unknown_fields=True, array_like=True):
    src: _Id
    msg: Control
