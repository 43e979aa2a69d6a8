"""One node process on zenoh: the same sans-I/O node logic, driven by wall-clock time and real
messages (DESIGN.md §3, §4). This is what `tartarus node` runs, and what the launcher starts.

The process joins the router as a client, fetches the run's spec and the current topology
epochs from the controller, builds its own node from the run seed, declares its liveliness
token, and waits for `go`. Zenoh callbacks only put raw bytes on a queue; one thread decodes
them and calls the node, so node logic is never entered concurrently.

Links: the node subscribes to the `tx` key of every node that is its neighbour in the next
epoch, the current one or the three before it (under load a frame can sit in its sender's
zenoh queue for over an epoch; a narrower window lost 0.1-0.45 % of frames with 100 nodes).
Every frame carries the epoch its sender was in; it is taken as received only if the sender
was a neighbour in that epoch, so delivery follows the edges at send time whatever the delay,
and sends and receives are counted alike on both sides.
"""

from __future__ import annotations

import heapq
import math
import os
import queue
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from tartarus_py.accounting import Accounting
from tartarus_py.codec import Codec, Rejected
from tartarus_py.config import RunSpec, ZenohSettings
from tartarus_py.control import (
    CONTROLLER,
    Collect,
    ControlEnvelope,
    Epoch,
    Epochs,
    Go,
    Quiesce,
    Report,
    Spec,
    Status,
    Stop,
)
from tartarus_py.emulate import RunSeeds, build_node
from tartarus_py.events import Broadcast, Schedule, Send
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.keys import Keys
from tartarus_py.messages import KIND, KINDS
from tartarus_py.zsession import ZenohError, client_config, direct, open_session

__all__ = ["NodeArgs", "NodeDriver", "main"]

_KEEP_EPOCHS = 8
_NODE_RUNTIME = (
    "(app: (worker_threads: 2), acc: (handover: app), tx: (handover: app), "
    "rx: (handover: app), net: (handover: app))"
)
_DATA, _CTL, _TOPO, _GONE = "data", "ctl", "topo", "gone"
_WAKE = ("wake", None)


@dataclass(frozen=True)
class NodeArgs:
    """What a node process needs: where the router is, which run, which id, the swarm key."""

    endpoint: str
    run: str
    node: int
    key: bytes
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)
    user: str = ""
    password: str = ""
    spec_timeout: float = 10.0


class NodeDriver:
    def __init__(self, args: NodeArgs) -> None:
        self.args = args
        self.me = args.node
        self.keys = Keys(args.run)
        self.codec = Codec(args.key)
        self.ctl = Codec(args.key, ControlEnvelope)
        self.q: queue.SimpleQueue = queue.SimpleQueue()  # data frames
        self.cq: queue.SimpleQueue = queue.SimpleQueue()  # control and topology: served first
        self.adj: dict[int, frozenset[int]] = {}  # epoch -> my neighbours
        self.subs: dict[int, Any] = {}  # neighbour id -> subscriber of its tx key
        self.rx_pubs: dict[int, Any] = {}
        self.timers: list[tuple[float, int, Any]] = []
        self.timer_seq = 0
        self.rejected: Counter[str] = Counter()
        self.undeliverable = 0
        self.t0: float | None = None
        self.period = 1.0
        self.quiesced = False
        self.stopped = False
        self.started = False
        self.iterations = 0
        self.last_status: tuple | None = None
        self.collect = False
        self.sub_epoch: int | None = None
        self._closers: list[Any] = []

    # --- lifecycle -------------------------------------------------------------------------

    def run(self) -> None:
        a = self.args
        self.session = open_session(
            client_config(a.zenoh, a.endpoint, user=a.user, password=a.password), joining=a.endpoint
        )
        try:
            self._setup()
            self._loop()
        finally:
            for obj in reversed(
                self._closers + list(self.subs.values()) + list(self.rx_pubs.values())
            ):
                try:
                    obj.undeclare()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass
            self.session.close()

    def _setup(self) -> None:
        s, k = self.session, self.keys
        self.spec = self._fetch_spec()
        spec = self.spec
        if not 0 <= self.me < spec.nodes:
            raise ZenohError(f"node id {self.me} is not in run {k.run} (0..{spec.nodes - 1})")
        seeds = RunSeeds(spec)
        self.node = build_node(spec, self.me, seeds, ProgramRegistry.builtin())
        self.timing = np.random.default_rng(seeds.timing[self.me])
        self.p = spec.params
        self.acc = Accounting(spec.nodes, self.p.counting)
        put = self.q.put

        def cput(item: tuple) -> None:
            self.cq.put(item)
            put(_WAKE)  # wake the loop if it is waiting for data

        self._closers.append(
            s.declare_subscriber(k.ctl, direct(lambda x: cput((_CTL, x.payload.to_bytes()))))
        )
        self._closers.append(
            s.declare_subscriber(k.topo, direct(lambda x: cput((_TOPO, x.payload.to_bytes()))))
        )
        self._closers.append(
            s.declare_subscriber(
                k.rx(self.me), direct(lambda x: put((_DATA, x.payload.to_bytes())))
            )
        )
        self._closers.append(
            s.liveliness().declare_subscriber(
                k.controller,
                direct(
                    lambda x: cput((_GONE, None)) if x.kind == zenoh.SampleKind.DELETE else None
                ),
            )
        )
        self.tx = s.declare_publisher(
            k.tx(self.me), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.status_pub = s.declare_publisher(
            k.status(self.me), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._closers += [self.tx, self.status_pub]
        for reply in s.get(k.topo, timeout=self.args.spec_timeout):
            if reply.ok is not None:
                self._on_topo(reply.ok.payload.to_bytes())
        if not self.adj:
            raise ZenohError(f"the controller of run {k.run} sent no topology")
        self._closers.append(s.liveliness().declare_token(k.alive(self.me)))

    def _fetch_spec(self) -> RunSpec:
        for reply in self.session.get(self.keys.spec, timeout=self.args.spec_timeout):
            if reply.ok is None:
                continue
            try:
                env = self.ctl.decode(reply.ok.payload.to_bytes())
            except Rejected as exc:
                raise ZenohError(
                    f"the spec of run {self.keys.run} was refused ({exc.reason}): "
                    "is the swarm key the controller's?"
                ) from None
            if env.src == CONTROLLER and isinstance(env.msg, Spec):
                return env.msg.spec
        raise ZenohError(f"no controller answers for run {self.keys.run} at {self.args.endpoint}")

    # --- the loop ------------------------------------------------------------------------------

    def now(self) -> float:
        """Time in iterations since go."""
        return 0.0 if self.t0 is None else (time.time() - self.t0) / self.period

    def _loop(self) -> None:
        while not self.stopped:
            # Control and topology first: a node behind on data must not apply epochs late.
            while True:
                try:
                    self._handle(*self.cq.get_nowait())
                except queue.Empty:
                    break
            try:
                item = self.q.get(timeout=self._wait() if self.cq.empty() else 0.0)
            except queue.Empty:
                item = None
            if item is not None:
                self._handle(*item)
            if self.collect and self.q.empty():
                self.collect = False
                self._report()
            self._due()
            self._publish_status()

    def _wait(self) -> float:
        if self.t0 is None or self.quiesced:
            return 0.2
        due = [] if self.iterations >= self.p.iterations else [self.next_at]
        if self.timers:
            due.append(self.timers[0][0])
        if not due:
            return 0.2
        return min(0.2, max(0.0, (self.t0 + min(due) * self.period) - time.time()))

    def _due(self) -> None:
        if self.t0 is None or self.quiesced:
            return
        now = self.now()
        if self.iterations < self.p.iterations and now >= self.next_at:
            if not self.started:
                self.started = True
                self._dispatch(self.node.on_start(now))
            else:
                self.iterations += 1
                self._dispatch(self.node.on_iteration(now))
            j = self.p.jitter
            self.next_at += 1.0 + j * (2.0 * self.timing.random() - 1.0) if j else 1.0
        while self.timers and self.timers[0][0] <= now and not self.quiesced:
            _, _, event = heapq.heappop(self.timers)
            self._dispatch(self.node.on_timer(now, event))
        if self._epoch() != self.sub_epoch:  # the wanted set changes only with the epoch
            self._resubscribe()

    # --- incoming ------------------------------------------------------------------------------

    def _handle(self, kind: str, payload: bytes | None) -> None:
        if kind == _DATA:
            self._on_data(payload)
        elif kind == _CTL:
            self._on_ctl(payload)
        elif kind == _TOPO:
            self._on_topo(payload)
        elif kind == _GONE:
            self.stopped = True  # the controller is gone: nobody will collect or stop us

    def _on_data(self, frame: bytes) -> None:
        try:
            env = self.codec.decode(frame)
        except Rejected as exc:
            self.rejected[exc.reason] += 1
            return
        nbrs = self.adj.get(env.epoch)
        if nbrs is None:
            self.rejected["epoch"] += 1
            return
        if env.src not in nbrs:
            return  # not a link in the epoch it was sent in: the sender did not send it to us
        msg = env.msg
        self.acc.receive(self.me, KIND[type(msg)], len(frame))
        if not self.quiesced and self.t0 is not None:
            self._dispatch(self.node.on_message(self.now(), env.src, msg))

    def _control(self, frame: bytes) -> Any:
        """The message of a control frame from the controller, or None (refusal counted)."""
        try:
            env = self.ctl.decode(frame)
        except Rejected as exc:
            self.rejected["control-" + exc.reason] += 1
            return None
        if env.src != CONTROLLER:
            self.rejected["control-source"] += 1
            return None
        return env.msg

    def _on_ctl(self, frame: bytes) -> None:
        msg = self._control(frame)
        if isinstance(msg, Go) and self.t0 is None:
            self.t0, self.period = msg.t0, msg.period
            self.next_at = float(self.timing.random())  # start phase, as in the sim backend
        elif isinstance(msg, Quiesce):
            self.quiesced = True
        elif isinstance(msg, Collect):
            self.collect = True  # answered once every data frame already queued is counted
        elif isinstance(msg, Stop):
            self.stopped = True

    def _on_topo(self, frame: bytes) -> None:
        msg = self._control(frame)
        if msg is None:
            return
        epochs = msg.epochs if isinstance(msg, Epochs) else [msg]
        for ep in epochs:
            if isinstance(ep, Epoch) and self.me < len(ep.adj):
                self.adj[ep.epoch] = frozenset(ep.adj[self.me])
        for old in sorted(self.adj)[:-_KEEP_EPOCHS]:
            del self.adj[old]
        self._resubscribe()

    # --- outgoing ------------------------------------------------------------------------------

    def _epoch(self) -> int:
        """The epoch to send in: the current one by the clock, or the newest known before it."""
        e = math.floor(self.now() / self.p.rewire_every) if self.t0 is not None else 0
        if e in self.adj:
            return e
        known = [k for k in self.adj if k <= e]
        return max(known) if known else min(self.adj)

    def _dispatch(self, actions: list) -> None:
        if self.quiesced or not actions:
            return
        for a in actions:
            kind = type(a)
            if kind is Broadcast:
                e = self._epoch()
                nbrs = self.adj[e]
                frame = self.codec.encode(self.me, a.msg, e)
                self.acc.transmit(self.me, KIND[type(a.msg)], len(frame), len(nbrs), True)
                if nbrs:
                    self.tx.put(frame)
            elif kind is Send:
                e = self._epoch()
                if a.dst in self.adj[e]:
                    frame = self.codec.encode(self.me, a.msg, e)
                    self.acc.transmit(self.me, KIND[type(a.msg)], len(frame), 1, False)
                    self._rx_pub(a.dst).put(frame)
                else:
                    self.undeliverable += 1
                    self._dispatch(self.node.on_send_failed(self.now(), a.dst, a.msg))
            elif kind is Schedule:
                self.timer_seq += 1
                heapq.heappush(self.timers, (self.now() + a.delay, self.timer_seq, a.event))

    def _rx_pub(self, dst: int) -> Any:
        pub = self.rx_pubs.get(dst)
        if pub is None:
            pub = self.session.declare_publisher(
                self.keys.rx(dst), congestion_control=zenoh.CongestionControl.BLOCK
            )
            self.rx_pubs[dst] = pub
        return pub

    def _resubscribe(self) -> None:
        """Listen only to nodes that are my neighbours in the next epoch, the current one or
        the three before it, so zenoh delivers along the emulated edges (module docstring)."""
        e = self._epoch() if self.adj else 0
        self.sub_epoch = e
        want: set[int] = set()
        for k in (e - 3, e - 2, e - 1, e, e + 1):
            want |= self.adj.get(k, frozenset())
        have = set(self.subs)
        if want == have:
            return
        put = self.q.put
        for j in want - have:
            self.subs[j] = self.session.declare_subscriber(
                self.keys.tx(j), direct(lambda x: put((_DATA, x.payload.to_bytes())))
            )
        for j in have - want:
            self.subs.pop(j).undeclare()

    def _publish_status(self) -> None:
        if self.t0 is None:
            return
        host = getattr(self.node, "host", None)
        state = (
            self.node.solved,
            len(host.residents) if host else 0,
            self.iterations >= self.p.iterations,
            self.quiesced,
        )
        if state != self.last_status:
            self.last_status = state
            status = Status(
                node=self.me,
                t=round(max(0.0, self.now()), 6),
                solved=state[0],
                residents=state[1],
                done=state[2],
                quiesced=state[3],
            )
            self.status_pub.put(self.ctl.seal(ControlEnvelope(self.me, status)))

    def _report(self) -> None:
        acc, me = self.acc, self.me
        host = getattr(self.node, "host", None)
        rejected = Counter(self.rejected)
        rejected.update(self.node.rejected)
        report = Report(
            node=me,
            by_kind={
                k: [
                    acc.sends[k][me],
                    acc.receives[k][me],
                    acc.bytes_sent[k][me],
                    acc.bytes_received[k][me],
                ]
                for k in KINDS
            },
            evaluations=self.node.learner.evaluations,
            migrations=host.migrations if host else 0,
            hello_rounds=host.hellos if host else 0,
            undeliverable=self.undeliverable,
            rejected=dict(rejected),
            cpu_s=time.process_time(),
        )
        self.session.put(
            self.keys.report(me),
            self.ctl.seal(ControlEnvelope(me, report)),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )


def _terminate(signum: int, frame: Any) -> None:
    raise SystemExit(143)


def main(args: NodeArgs, launched: bool = True) -> None:
    """Process entry point. A launched node leaves Ctrl-C to its launcher; SIGTERM closes the
    session on the way out. Errors are one line on stderr and exit status 2."""
    if launched:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A node sends a few small messages per iteration: one pool of two zenoh worker threads is
    # plenty, where zenoh's default of several pools costs ~17 threads (and their malloc
    # arenas) per process. Read when the first session opens; an explicit setting wins.
    os.environ.setdefault("ZENOH_RUNTIME", _NODE_RUNTIME)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        NodeDriver(args).run()
    except ZenohError as exc:
        print(f"tartarus node {args.node}: error: {exc}", file=sys.stderr)
        sys.exit(2)
