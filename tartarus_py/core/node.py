"""What a backend drives: node logic as a small state machine of events and actions.

Node logic owns its state and nothing else: no clock, no socket, no simpy. It is called with an
event and returns actions (`tartarus_py.core.actions`); the interpreter carries them out. The
same object runs under the sim backend, in a zenoh node process and in a test with no backend
(docs/architecture.md, "Core").
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Protocol, runtime_checkable

from tartarus_py.core.actions import Action

__all__ = [
    "COUNTERS",
    "Hosting",
    "Logged",
    "NodeBase",
    "NodeLogic",
    "StartsLate",
    "Traced",
    "ipkt_host",
]

COUNTERS = ("evaluations", "migrations", "hello_rounds")
"""What every node counts for its results row, whatever the experiment."""


class NodeLogic(Protocol):
    """The events a node takes (`now`: the backend's clock, in iterations) and what it tells."""

    id: int
    rejected: Counter[str]  # messages it refused, by reason

    @property
    def solved(self) -> bool:
        """Holds a solution now (experiments that converge; False for the others)."""
        ...

    @property
    def hosted(self) -> int:
        """iPkts it holds now (a node that dies takes them with it)."""
        ...

    def counters(self) -> dict[str, int]:
        """Its `COUNTERS`, for the results row; an iPkt host adds its `ledger`."""
        ...

    def result(self) -> dict[str, Any]:
        """What its experiment records of it at the end (JSON-like; {} for none)."""
        ...

    def on_start(self, now: float) -> list[Action]: ...
    def on_iteration(self, now: float) -> list[Action]: ...
    def on_message(self, now: float, src: int, msg: Any) -> list[Action]: ...
    def on_timer(self, now: float, event: Any) -> list[Action]: ...
    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]: ...

    def on_done(self, now: float) -> list[Action]:
        """Its last iteration is over (e.g. a robot's testing phase runs now)."""
        ...

    def close(self) -> None:
        """Release what it holds (a robot's body)."""
        ...


@runtime_checkable
class StartsLate(Protocol):
    """Node logic that can join a run under way (a robot back after losing its brick, on
    zenoh): told the iterations it missed before its start, so that what follows the run's
    clock (a light schedule) stays in step with the other nodes."""

    def start_late(self, iterations: int) -> None: ...


@runtime_checkable
class Traced(Protocol):
    """Node logic that reports more than its messages to a trace (core/trace.py): a robot's
    trainer, each control step's pose (`--trace`)."""

    def record_to(self, rec: Any) -> None: ...


@runtime_checkable
class Logged(Protocol):
    """Node logic that keeps event records (a robot's per-iteration log): `drain()` gives
    those logged since the last call, for a node process to write as it goes."""

    def drain(self) -> list[dict[str, Any]]: ...


@runtime_checkable
class Hosting(Protocol):
    """Node logic that hosts iPkts (ipm/host.py's `IPktHost`): its status names them, and
    its frames' replay window admits the host's door."""

    host: Any


def ipkt_host(node: Any) -> Any:
    """The iPkt host of node logic that has one (`Hosting`, its `host` set), else None."""
    return node.host if isinstance(node, Hosting) else None


class NodeBase:
    """Defaults for the events and reports a node does not need."""

    def __init__(self, node_id: int) -> None:
        self.id = node_id
        self.rejected: Counter[str] = Counter()

    @property
    def solved(self) -> bool:
        return False

    @property
    def hosted(self) -> int:
        return 0

    def counters(self) -> dict[str, int]:
        return dict.fromkeys(COUNTERS, 0)

    def result(self) -> dict[str, Any]:
        return {}

    def on_start(self, now: float) -> list[Action]:
        return []

    def on_timer(self, now: float, event: Any) -> list[Action]:
        return []

    def on_send_failed(self, now: float, dst: int, msg: Any) -> list[Action]:
        return []

    def on_done(self, now: float) -> list[Action]:
        return []

    def close(self) -> None:
        pass
