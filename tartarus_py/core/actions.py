"""Actions that sans-I/O node logic returns to its driver (docs/architecture.md, "Core").

Node logic never does I/O: it is called with an event (`on_start`, `on_iteration`,
`on_message`, `on_timer`, `on_send_failed`, `on_done`) and returns a list of these actions,
which the interpreter (`tartarus_py.core.interpreter`) carries out for the backend.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Action", "Broadcast", "Schedule", "Send"]


@dataclass(frozen=True, slots=True, kw_only=True)
class Send:
    """Send `msg` to node `dst`, which must be a current neighbour (else `on_send_failed`)."""

    dst: int
    msg: Any


@dataclass(frozen=True, slots=True, kw_only=True)
class Broadcast:
    """Send `msg` to every current neighbour (possibly none)."""

    msg: Any


@dataclass(frozen=True, slots=True, kw_only=True)
class Schedule:
    """Call the node's `on_timer(now, event)` after `delay` iterations of time."""

    delay: float
    event: Any


Action = Send | Broadcast | Schedule
