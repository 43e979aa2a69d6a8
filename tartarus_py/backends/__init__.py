"""Backends drive sans-I/O node logic (DESIGN.md §3).

A backend owns the clock, the links and the codec; node logic (`tartarus_py.node.NodeLogic`)
owns nothing but its state. What a backend must do, whichever it is (`sim` here; a zenoh
process per node, or a robot's own loop, later):

- call `on_start(now)` once, then `on_iteration(now)` at the end of each evaluation period;
- carry out the returned actions: `Broadcast` to the current neighbours, `Send` to one
  neighbour (or call `on_send_failed(now, dst, msg)` when it is not one), `Schedule` a later
  `on_timer(now, event)`;
- encode every message with `tartarus_py.codec.Codec` and count it with
  `tartarus_py.accounting.Accounting`; decode what arrives (refusals are counted, never raised
  into the node) and hand it to `on_message(now, src, msg)`;
- on `quiesce()`, stop starting iterations and sending, but deliver what is in flight.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["Backend"]


class Backend(Protocol):
    def run(self) -> float:
        """Drive the nodes to the end of the run; return the end time in iterations."""
        ...

    def quiesce(self) -> None:
        """End the run: no new iterations or sends; messages in flight are still delivered."""
        ...
