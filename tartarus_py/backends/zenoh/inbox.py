"""What a zenoh node receives, drained by the node's own loop (docs/zenoh.md, "The receive path").

Most data frames (a controller, an iPkt, a reply) change only what the node uses at its next
iteration or timer, so they wait in a zenoh FIFO channel on `.../node/<me>/rx/*` until the
loop takes them with `try_recv` at its next deadline: zenoh's thread pushes them without
entering Python, and they wake nobody. Frames the receiver answers at once (a hello: the wire
marks their types `answered`) come on `.../node/<me>/now/*`, and control and topology frames
on `ctl` and `topo`: these few take a direct callback that queues them and wakes the loop.
What the loop does with a frame and when it sees it are the same as in the sim backend, where
a message is handled on arrival: an unanswered frame handled at the next deadline changes
nothing before it (docs/interpretations.md, "When a frame is handled").

A full FIFO channel holds zenoh's reader back (no frame is dropped here; a node that cannot
drain for 0.5 s loses its link, as a hung node does: docs/zenoh.md, "A hung node"). The
callback queues are bounded; what does not fit is dropped and counted.
"""

from __future__ import annotations

import threading
from collections import Counter, deque
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import direct

__all__ = ["CONTROL_QUEUE", "DATA_QUEUE", "PROMPT_QUEUE", "Inbox", "wait_any"]

DATA_QUEUE = 20_000  # frames the FIFO channel holds before zenoh's reader waits for the node
PROMPT_QUEUE = 5_000  # answered frames waiting: more are dropped and counted (queue-full)
CONTROL_QUEUE = 1_000  # control frames waiting: more are dropped and counted (queue-full-control)


class Inbox:
    """Node `me`'s FIFO channel, its queue of answered frames, its control queue (`ctl` and
    `topo` frames, tagged with `control`'s two names), and the event that wakes its loop
    (`wake`: one the nodes of a packed process share, pack.py)."""

    def __init__(
        self,
        session: Any,
        keys: Keys,
        me: int,
        control: tuple[str, str],
        wake: threading.Event | None = None,
    ) -> None:
        self.dropped: Counter[str] = Counter()  # written by zenoh threads, under `lock`
        self.lock = threading.Lock()
        self.cq: deque[tuple[str, bytes]] = deque()
        self.pq: deque[tuple[bytes, int]] = deque()
        self.asleep = False  # the loop is (about to be) waiting on `_event`
        self._event = wake if wake is not None else threading.Event()
        self.fifo = session.declare_subscriber(
            keys.inbox(me), zenoh.handlers.FifoChannel(DATA_QUEUE)
        )
        self.subs = [
            self.fifo,
            session.declare_subscriber(keys.prompt_inbox(me), direct(self._on_prompt)),
        ]
        for tag, key in zip(control, (keys.ctl, keys.topo(me)), strict=True):
            self.subs.append(session.declare_subscriber(key, direct(self._on_control(tag))))

    # --- the loop's side -------------------------------------------------------------------

    def control(self) -> tuple[str, bytes] | None:
        """The oldest control frame (tag, bytes), or None."""
        try:
            return self.cq.popleft()
        except IndexError:
            return None

    def frame(self) -> tuple[bytes, int] | None:
        """The next data frame and the sender its key names (-1: none), answered frames
        first; None once both are empty."""
        if self.pq:
            return self.pq.popleft()
        sample = self.fifo.try_recv()
        if sample is None:
            return None
        src = Keys.node_of(str(sample.key_expr))
        return sample.payload.to_bytes(), -1 if src is None else src

    def wait(self, seconds: float) -> None:
        """Sleep until a control or answered frame comes, or `seconds` have passed."""
        wait_any([self], self._event, seconds)

    def close(self) -> None:
        """Undeclare the subscribers (each on its own: the session may be going)."""
        for sub in self.subs:
            try:
                sub.undeclare()
            except Exception:  # noqa: BLE001 - close the rest anyway
                pass

    # --- zenoh's side ------------------------------------------------------------------------

    def _count(self, what: str) -> None:
        with self.lock:
            self.dropped[what] += 1

    def _on_prompt(self, sample: Any) -> None:
        if len(self.pq) >= PROMPT_QUEUE:  # a flood: the node iterates on, the loss is counted
            self._count("queue-full")
            return
        src = Keys.node_of(str(sample.key_expr))
        self.pq.append((sample.payload.to_bytes(), -1 if src is None else src))
        if self.asleep:
            self._event.set()

    def _on_control(self, tag: str) -> Any:
        def on_sample(sample: Any) -> None:
            if len(self.cq) >= CONTROL_QUEUE:
                self._count("queue-full-control")
                return
            self.cq.append((tag, sample.payload.to_bytes()))
            if self.asleep:
                self._event.set()

        return on_sample


def wait_any(inboxes: list[Inbox], event: threading.Event, seconds: float) -> None:
    """Sleep until a control or answered frame comes to any of `inboxes` (which all set
    `event`), or `seconds` have passed."""
    if seconds <= 0.0:
        return
    for box in inboxes:
        box.asleep = True  # before looking at the queues: a callback after this wakes us
    if not any(box.cq or box.pq for box in inboxes):
        event.wait(seconds)
    for box in inboxes:
        box.asleep = False
    event.clear()
