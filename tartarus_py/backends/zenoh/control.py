"""Control messages of a zenoh run (controller <-> node processes), as msgspec schemas.

They travel in the same HMAC frame as data messages (`Codec(key, ControlEnvelope)`), so a
forged `stop` or topology is refused like a forged iPkt. The spec names the run's experiment
and carries its parameters as that experiment encodes them; a node process decodes them with
the experiment's own schema (tartarus_py.experiments.resolve).
"""

from __future__ import annotations

from collections import Counter
from typing import Annotated, Any

import msgspec

from tartarus_py.core.codec import Codec, Rejected
from tartarus_py.core.record import NodeReport

__all__ = [
    "CONTROLLER",
    "JOINER",
    "Collect",
    "Control",
    "ControlEnvelope",
    "Epoch",
    "Epochs",
    "Go",
    "Join",
    "Quiesce",
    "Refused",
    "Report",
    "Slot",
    "Spec",
    "Status",
    "Stop",
    "from_controller",
]

CONTROLLER = 2**31  # the sender id of the launcher / topology controller
JOINER = 2**31 - 1  # the sender id of a node that has no id yet

_Id = Annotated[int, msgspec.Meta(ge=0, le=2**31)]
_Count = Annotated[int, msgspec.Meta(ge=0)]
_Text = Annotated[str, msgspec.Meta(max_length=200)]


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
    """A node's state: solved flag, iPkts hosted, iterations done, cap reached (and what its
    last iteration starts run: `testing` while it runs), quiesced; t in iterations. Sent when
    it changes, and every second."""

    node: _Id
    t: float
    solved: bool
    residents: _Count
    done: bool
    quiesced: bool = False
    iterations: _Count = 0
    testing: bool = False


class Report(msgspec.Struct, frozen=True, tag="report", forbid_unknown_fields=True):
    """A node's final counters and result."""

    report: NodeReport


class Spec(msgspec.Struct, frozen=True, tag="spec", forbid_unknown_fields=True):
    """The run a node belongs to: its experiment (a registered name or 'module:Class') and
    that experiment's encoded parameters; every node builds its own logic from it."""

    experiment: Annotated[str, msgspec.Meta(min_length=1, max_length=200)]
    spec: msgspec.Raw
    nodes: Annotated[int, msgspec.Meta(ge=1, le=1_000_000)]


class Join(msgspec.Struct, frozen=True, tag="join", forbid_unknown_fields=True):
    """A node from elsewhere asks a run for an id: `node` (-1: any free one); with `claim`
    False it only asks whether the run waits for nodes."""

    node: Annotated[int, msgspec.Meta(ge=-1, le=2**31)]
    claim: bool


class Slot(msgspec.Struct, frozen=True, tag="slot", forbid_unknown_fields=True):
    """The controller's answer to a join: the run, and the id granted (-1 for a probe)."""

    run: _Text
    node: Annotated[int, msgspec.Meta(ge=-1, le=2**31)]


class Refused(msgspec.Struct, frozen=True, tag="refused", forbid_unknown_fields=True):
    """The controller refuses a join, saying why in one line."""

    run: _Text
    reason: _Text


Control = (
    Go | Quiesce | Collect | Stop | Epoch | Epochs | Status | Report | Spec | Join | Slot | Refused
)


class ControlEnvelope(msgspec.Struct, frozen=True, forbid_unknown_fields=True, array_like=True):
    src: _Id
    msg: Control


def from_controller(ctl: Codec, frame: bytes, rejected: Counter[str]) -> Any:
    """The message of a control frame the controller signed, or None: a frame that fails to
    decode, or that another sender signed, is counted in `rejected` as `control-<reason>`."""
    try:
        env = ctl.decode(frame)
    except Rejected as exc:
        rejected["control-" + exc.reason] += 1
        return None
    if env.src != CONTROLLER:
        rejected["control-source"] += 1
        return None
    return env.msg
