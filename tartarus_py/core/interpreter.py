"""The one interpreter of node actions, for every driver (docs/architecture.md, "Core").

A driver (the sim backend, a zenoh node process, the test harness) owns time and links; the
interpreter does everything else with what nodes return: it encodes each message with the
experiment's codec (the frame carries the sender's topology epoch), counts it in the
accounting, checks that a unicast goes to a current neighbour (and tells the node when it does
not), hands timers to the driver, and decodes what arrives (refusals are counted, never
raised into a node). A driver implements `Port`: four small methods.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Collection, Mapping
from typing import Any, Protocol

from tartarus_py.core.accounting import Accounting
from tartarus_py.core.actions import Broadcast, Schedule, Send
from tartarus_py.core.codec import Codec, Rejected
from tartarus_py.core.node import NodeLogic

__all__ = ["Interpreter", "Port", "Recording", "Trace"]

# trace(now, src, dsts, msg, nbytes) is called at every transmission (tests use it).
Trace = Callable[[float, int, tuple[int, ...], Any, int], None]


class Recording(Protocol):
    """What records a run's trace (core/trace.py's Recorder): told every transmission, with
    its epoch and whether it was a broadcast, and every frame handed to receivers."""

    def sent(
        self, now: float, src: int, dsts: tuple[int, ...], msg: Any, epoch: int, broadcast: bool
    ) -> None: ...

    def received(self, now: float, dsts: tuple[int, ...], src: int, kind: str) -> None: ...


class Port(Protocol):
    """What a driver provides to the interpreter."""

    def now(self) -> float:
        """The driver's clock, in iterations."""
        ...

    def links(self, node: int) -> tuple[int, tuple[int, ...], Collection[int]]:
        """(epoch, neighbours in order, neighbours as a set) of `node` now, from one reading
        of the clock, so that a frame's epoch and its receivers always agree."""
        ...

    def send(
        self, src: int, dsts: tuple[int, ...], frame: bytes, broadcast: bool, prompt: bool
    ) -> None:
        """Put `frame` on the links from `src` to `dsts` (never empty). `prompt`: its
        receivers answer it at once (its type is in the wire's `prompt`)."""
        ...

    def set_timer(self, node: int, delay: float, event: Any) -> None:
        """Call `Interpreter.timer(node, event)` after `delay` iterations."""
        ...


class Interpreter:
    """Carries out the actions of `nodes` (id -> node logic) through `port`.

    `active` is False before a run starts and after it is quiesced: nodes are then handed no
    messages and nothing is sent, while what arrives is still counted. `on_change(node)` is
    called after a node handled an iteration, a message or its end (the sim backend follows
    the nodes' solved state with it).
    """

    def __init__(
        self,
        nodes: Mapping[int, NodeLogic],
        codec: Codec,
        accounting: Accounting,
        kind_of: Mapping[type, str],
        port: Port,
        *,
        on_change: Callable[[int], None] | None = None,
        trace: Trace | None = None,
        recorder: Recording | None = None,
        prompt: Collection[type] = frozenset(),
    ) -> None:
        self.nodes = nodes
        self.codec = codec
        self.acc = accounting
        self.kind_of = kind_of
        self.port = port
        self.now = port.now
        self.on_change = on_change
        self.trace = trace
        self.recorder = recorder
        self.prompt = prompt
        self.active = True
        self.undeliverable: Counter[int] = Counter()  # per sender: sends to a non-neighbour
        self.rejected: Counter[str] = Counter()  # frames refused at decoding, per receiver
        self.seq: dict[int, int] = {}  # per sender: the number of its last frame

    # --- events into nodes -------------------------------------------------------------------

    def start(self, i: int) -> None:
        self.dispatch(i, self.nodes[i].on_start(self.now()))

    def iterate(self, i: int) -> None:
        self.dispatch(i, self.nodes[i].on_iteration(self.now()))
        if self.on_change is not None:
            self.on_change(i)

    def done(self, i: int) -> None:
        self.dispatch(i, self.nodes[i].on_done(self.now()))
        if self.on_change is not None:
            self.on_change(i)

    def timer(self, i: int, event: Any) -> None:
        if self.active:
            self.dispatch(i, self.nodes[i].on_timer(self.now(), event))

    def deliver(
        self,
        frame: bytes,
        dsts: tuple[int, ...],
        src: int | None = None,
        admit: Callable[[int, Any], bool] | None = None,
    ) -> None:
        """A frame arrives at `dsts`. It is decoded once; `src`, if the link tells it, must be
        the envelope's sender; `admit(dst, envelope)` may drop it at a receiver (a zenoh node
        keeps only frames from a neighbour of the frame's epoch)."""
        try:
            env = self.codec.decode(frame)
            if src is not None and env.src != src:
                raise Rejected("source")
        except Rejected as exc:
            # A refused frame is counted per receiver, not as a receive of any message kind.
            self.rejected[exc.reason] += len(dsts)
            return
        msg, sender = env.msg, env.src
        kind = self.kind_of[type(msg)]
        size = len(frame)
        receive, nodes, on_change = self.acc.receive, self.nodes, self.on_change
        now = self.now()  # one arrival, one moment
        rec = self.recorder
        if rec is not None and admit is None:
            rec.received(now, dsts, sender, kind)  # every receiver gets it: one call for all
            rec = None
        for d in dsts:  # the hot path of every run: names bound once
            if admit is not None and not admit(d, env):
                continue
            receive(d, kind, size)
            if rec is not None:
                rec.received(now, (d,), sender, kind)
            if self.active:
                actions = nodes[d].on_message(now, sender, msg)
                if actions:
                    self.dispatch(d, actions)
                if on_change is not None:
                    on_change(d)

    # --- actions out of nodes ----------------------------------------------------------------

    def dispatch(self, i: int, actions: list) -> None:
        if not self.active or not actions:
            return
        for a in actions:
            kind = type(a)
            if kind is Broadcast:
                epoch, nbrs, _ = self.port.links(i)
                self._transmit(i, epoch, nbrs, a.msg, True)
            elif kind is Send:
                epoch, _, nbr_set = self.port.links(i)
                if a.dst in nbr_set:
                    self._transmit(i, epoch, (a.dst,), a.msg, False)
                else:
                    self.undeliverable[i] += 1
                    self.dispatch(i, self.nodes[i].on_send_failed(self.now(), a.dst, a.msg))
            elif kind is Schedule:
                self.port.set_timer(i, a.delay, a.event)
            else:
                raise TypeError(f"node {i} returned {a!r}, which is not an action")

    def _transmit(
        self, src: int, epoch: int, dsts: tuple[int, ...], msg: Any, broadcast: bool
    ) -> None:
        # Numbered per sender, addressed (-1: every neighbour): a receiver on a network can
        # refuse a replay or a frame re-sent to another node (docs/architecture.md).
        seq = self.seq[src] = self.seq.get(src, 0) + 1
        frame = self.codec.encode(src, msg, epoch, seq, -1 if broadcast else dsts[0])
        self.acc.transmit(src, self.kind_of[type(msg)], len(frame), len(dsts), broadcast)
        if self.trace is not None:
            self.trace(self.now(), src, dsts, msg, len(frame))
        if self.recorder is not None:
            self.recorder.sent(self.now(), src, dsts, msg, epoch, broadcast)
        if dsts:
            self.port.send(src, dsts, frame, broadcast, type(msg) in self.prompt)
