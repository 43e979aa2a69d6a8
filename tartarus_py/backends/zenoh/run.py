"""One zenoh run's control plane: the topology controller and the lifecycle (docs/zenoh.md).

For a run of any experiment, the controller serves the spec (the experiment's name and its
encoded parameters) and the topology epochs (queryables, for late joiners), starts one node
process per node it owns, answers the joins of nodes from elsewhere, waits for every node's
liveliness token, sends `go`, publishes each topology epoch ahead on the wall clock, follows
the nodes' status (convergence, progress), then quiesces, collects every node's report and
stops them. A node is alive from its signed readiness on (never from a liveliness token,
which anyone could declare); a node that dies is seen through its exit code or its silence
(liveness.py), recorded with the iPkts it held, and the run goes on. The controller beats on
the control key every BEAT_S, so nodes see it gone. On any exit every child is joined or
killed within a bounded time and every declaration is undone.
"""

from __future__ import annotations

import queue
import secrets
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import msgspec
import zenoh

from tartarus_py.backends.zenoh.control import (
    AHEAD,
    CONTROLLER,
    Beat,
    Channels,
    ControlEnvelope,
    Epoch,
    Go,
    Leave,
    Report,
    Spec,
    Status,
    Stop,
    join_codec,
    spec_codec,
)
from tartarus_py.backends.zenoh.ending import finish
from tartarus_py.backends.zenoh.join import JoinSlots, binds_ids, serve_join
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.liveness import Heartbeats
from tartarus_py.backends.zenoh.lives import Lives
from tartarus_py.backends.zenoh.pack import pack_ranges
from tartarus_py.backends.zenoh.process import (
    NodeArgs,
    check_rebuilds,
    end_processes,
    without_secrets,
)
from tartarus_py.backends.zenoh.process import main as node_main
from tartarus_py.backends.zenoh.record import run_record
from tartarus_py.backends.zenoh.reports import ReportBook
from tartarus_py.backends.zenoh.session import ZenohError, direct
from tartarus_py.backends.zenoh.statuses import StatusBook
from tartarus_py.backends.zenoh.topology import share_frames, shares_of
from tartarus_py.backends.zenoh.watch import WATCH_S, snapshot
from tartarus_py.core.codec import run_key
from tartarus_py.core.experiment import Experiment, build_topology
from tartarus_py.core.record import RunRecord
from tartarus_py.core.seeds import RunSeeds

__all__ = ["ZenohRun"]

_STOP_S = 5.0  # every child is joined or killed within this after a run ends
_START_LEAD_S = 0.1
BEAT_S = 0.5  # the controller's heartbeat on the control key
_BLOCK = zenoh.CongestionControl.BLOCK
PUMP_BUDGET = 5_000  # frames handled between two looks at the clock (a flood cannot stall us)
QUEUE_MAX = 50_000  # frames waiting for the controller: more are dropped and counted
STALL_S = 30.0  # past the cap, a node that shows no progress this long is waited for no more


class ZenohRun:
    """Runs `experiment` through `launcher` (its session, process context and settings);
    `local(i)` is what node process i is given of its local settings (its body)."""

    def __init__(
        self,
        launcher: Any,
        experiment: Experiment,
        local: Callable[[int], Mapping[str, Any]] | None = None,
        record: bool = False,
    ) -> None:
        self.l, self.record = launcher, record
        self.s: zenoh.Session = launcher.session
        self.experiment = experiment
        self.plan = plan = experiment.plan
        self.n = plan.nodes
        self.local = local
        self.join, self.bound_joins = launcher.z.join, binds_ids(launcher)
        if self.join > self.n:
            raise ZenohError(f"--join {self.join} is more than the run's {self.n} nodes")
        self.spec = msgspec.Raw(experiment.encode())
        check_rebuilds(experiment, bytes(self.spec), launcher.resolve)
        self.run_id = f"{plan.label}-{secrets.token_hex(8)}"
        self.keys = Keys(self.run_id)
        self.key = launcher.key or secrets.token_bytes(32)
        self.nonce = secrets.token_bytes(16)
        self.plane = Channels(run_key(self.key, self.run_id, self.nonce), CONTROLLER)
        self.spec_codec, self.join_codec = spec_codec(self.key, self.run_id), join_codec(self.key)
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        self.lock = threading.Lock()
        self.topology = build_topology(plan, RunSeeds(plan.run_seed, plan.nodes))
        self.epochs: dict[int, Epoch] = {}
        self.procs: dict[int, Any] = {}  # node -> its process (packed: one for several)
        self.processes: list[Any] = []
        self.placed: dict[str, list[int]] = {}  # host agent -> the nodes it runs (hosts.py)
        self.decls: list[Any] = []
        self.alive: set[int] = set()  # nodes whose signed readiness has come
        self.beats = Heartbeats(plan.period, launcher.z.router_grace)
        self.hung: set[int] = set()
        self.beat_at = self.router_checked_at = 0.0
        self.slots = JoinSlots(self.run_id, self.n, self.join)
        self.lives = Lives()
        self.dead = self.lives.dead  # node -> when it died (or left), in iterations
        self.rejected: Counter[str] = Counter()
        self.statuses = sb = StatusBook(plan.period, self.rejected)
        self.state, self.progress, self.events = sb.state, sb.progress, sb.events
        self.ahead = 2 * AHEAD * plan.rewire_every + 5.0 / plan.period  # skew: status-time
        self.book = ReportBook(experiment, self.rejected)
        self.reports, self.invalid = self.book.reports, self.book.invalid
        self.stopping, self.ctl_pub = False, None  # its control publisher, once declared
        self.t0: float | None = None
        self.watch_at, self.phase = 0.0, "starting"

    # --- control plane ---------------------------------------------------------------------

    def _seal(self, msg: Any, channel: str = "ctl") -> bytes:
        return self.plane.seal(channel, msg)

    def _put(self, pub: Any, msg: Any, channel: str = "ctl") -> None:
        try:
            pub.put(self._seal(msg, channel))
        except zenoh.ZError:  # no router at this moment (--connect): said again, or lost
            self.rejected["control-dropped"] += 1

    def _add_epoch(self) -> Epoch:
        e = len(self.epochs)
        if e:
            self.topology.advance()
        ep = Epoch(epoch=e, adj=[list(a) for a in self.topology.adj])
        with self.lock:
            self.epochs[e] = ep
        return ep

    def _serve_topo(self, query: Any) -> None:
        """A node asks for its shares of recent epochs, on its own key (zenoh thread)."""
        asked = str(query.key_expr)
        node = Keys.node_of(asked)
        if node is None or node >= self.n:
            return
        with self.lock:
            recent = [self.epochs[k] for k in sorted(self.epochs)[-(AHEAD + 2) :]]
        query.reply(asked, self._seal(shares_of(node, recent), "topo"))

    def _publish_epoch(self, ep: Epoch) -> None:
        """Each node's share of epoch `ep` on its own key (topology.py)."""
        for i, frame in share_frames(self.plane, ep.epoch, ep.adj):
            try:
                self.s.put(self.topo_keys[i], frame, congestion_control=_BLOCK)
            except zenoh.ZError:  # no router at this moment: the node asks again
                self.rejected["control-dropped"] += 1

    def _serve_spec(self, query: Any) -> None:
        spec = Spec(
            experiment=self.experiment.name,
            spec=self.spec,
            nodes=self.n,
            nonce=self.nonce,
            clock=time.time(),
            trace=self.record,
        )
        # Repeating a spec is harmless (the same run, the same bytes): no number to check.
        query.reply(self.keys.spec, self.spec_codec.seal(ControlEnvelope(CONTROLLER, 1, spec)))

    def _serve_join(self, query: Any) -> None:
        """A node from elsewhere asks for an id (zenoh thread)."""
        k, book, bound, dead = self.keys.join, self.slots, self.bound_joins, self.dead
        serve_join(
            query, k, self.join_codec, book, self.alive, self.lock, self.rejected, bound, dead
        )

    def _declare(self) -> None:
        s, k, q = self.s, self.keys, self.q

        def put(item: tuple) -> None:
            if q.qsize() >= QUEUE_MAX:
                self.rejected["queue-full-controller"] += 1  # zenoh threads: a rare path
                return
            q.put(item)

        for _ in range(1 + AHEAD):  # epochs are published AHEAD epochs in advance
            self._add_epoch()
        block = zenoh.CongestionControl.BLOCK
        self.ctl_pub = s.declare_publisher(k.ctl, congestion_control=block)
        self.topo_keys = [zenoh.KeyExpr(k.topo(i)) for i in range(self.n)]
        self.decls += [
            self.ctl_pub,
            s.declare_queryable(k.topo_all, self._serve_topo),
            s.declare_queryable(k.spec, self._serve_spec),
            s.declare_queryable(k.join, self._serve_join),
            s.declare_queryable(k.join_ids, self._serve_join),
            s.declare_subscriber(
                k.status_all,
                direct(lambda x: put(("status", str(x.key_expr), x.payload.to_bytes()))),
            ),
            s.declare_subscriber(
                k.report_all,
                direct(lambda x: put(("report", str(x.key_expr), x.payload.to_bytes()))),
            ),
        ]

    # --- the run -----------------------------------------------------------------------------

    def execute(self) -> RunRecord:
        t_start = time.perf_counter()
        try:
            self._declare()
            self._start_nodes()
            launch_s = time.perf_counter() - t_start
            self.phase = "running"
            end_t = self._drive()
            self._watch("ending")
            finish(self, _STOP_S)
            self._watch("done")
            return run_record(self, end_t, launch_s, time.perf_counter() - t_start)
        finally:
            self._cleanup()

    def _start_nodes(self) -> None:
        if self.n > self.l.nodes and self.l.accounts:
            raise ZenohError(f"run of {self.n} nodes on a launcher made for {self.l.nodes}")
        z, node_z = self.l.z, without_secrets(self.l.z)
        self.placed = self.l.place(self.run_id, self.n - self.join)
        remote = {i for nodes in self.placed.values() for i in nodes}
        here = 0 if remote else self.n - self.join  # with hosts, every node is on them
        local = (lambda i: dict(self.local(i))) if self.local else (lambda i: {})
        for first, last in pack_ranges(here, z.nodes_per_process):
            user, password = self.l.credentials(first, last)
            ids = tuple(range(first, last + 1))
            args = NodeArgs(
                self.l.endpoint,
                self.run_id,
                first,
                self.key,
                self.l.resolve,
                node_z,
                user,
                password,
                local(first),
                pack=ids if len(ids) > 1 else (),
                pack_local={i: local(i) for i in ids} if len(ids) > 1 else {},
            )
            proc = self.l.ctx.Process(
                target=node_main, args=(args,), daemon=True, name=f"tartarus-node-{first}"
            )
            self.processes.append(proc)
            self.procs.update(dict.fromkeys(ids, proc))
        # Each start() waits for the forkserver to report the new pid; a few at a time overlap
        # that wait with the forking (100 nodes: 1.4-1.7 s serially).
        with ThreadPoolExecutor(max_workers=4) as pool:
            list(pool.map(lambda proc: proc.start(), self.processes))
        if self.join and self.l.notify is not None:
            self.l.notify(self.run_id, self.l.endpoint, self.join)
        deadline = time.monotonic() + z.launch_timeout
        while len(self.alive) < self.n:
            self._pump(0.05)
            for i, proc in self.procs.items():
                if proc.exitcode is not None and i not in self.alive:
                    raise ZenohError(
                        f"node process {i} exited at start-up (exit code "
                        f"{proc.exitcode}); see its message above"
                    )
            if time.monotonic() > deadline:
                joined = len(self.alive & set(range(self.n - self.join, self.n)))
                waiting = f" ({joined} of {self.join} joined)" if self.join else ""
                raise ZenohError(
                    f"only {len(self.alive)} of {self.n} nodes of run {self.run_id} came alive "
                    f"within {z.launch_timeout:g} s{waiting}"
                )

    def _watch(self, phase: str | None = None) -> None:
        """A snapshot for observers (watch.py); lost, not retried, when there is no router."""
        self.watch_at = time.monotonic()
        self.phase = phase or self.phase
        try:
            self.s.put(self.keys.watch, snapshot(self, self._now(), self.phase))
        except zenoh.ZError:
            self.rejected["control-dropped"] += 1

    def _now(self) -> float:
        # On the monotonic clock (node.py does the same with go's wall-clock t0).
        return 0.0 if self.t0 is None else (time.monotonic() - self.t0_mono) / self.plan.period

    def _drive(self) -> float:
        p = self.plan
        self.t0 = time.time() + _START_LEAD_S
        self.t0_mono = time.monotonic() + _START_LEAD_S
        with self.lock:
            self.slots.close()  # a node that joined after go would never be told to start
        self._put(self.ctl_pub, Go(t0=self.t0, period=p.period))
        self.beat_at = time.monotonic()
        clock = p.clock  # epochs and the cap, on the run's clock (core/clock.py)
        stall = max(STALL_S, 20 * p.period)
        at_go = time.monotonic()
        self.progress.update({i: (0, False, at_go) for i in range(self.n)})
        while True:
            now = self._now()
            # Epoch e starts at e·R; publish e+AHEAD when e starts, so that a node whose queue
            # lags still subscribes to its new neighbours before they send to it.
            while clock.publish_next(now, len(self.epochs), AHEAD):
                self._publish_epoch(self._add_epoch())
            if clock.last_begun(now) and not self.slots.over:
                with self.lock:
                    self.slots.over = True  # a node back now would run at most an iteration
            self._pump(0.01)
            self._check_nodes()
            if self.beats.router_lost:  # nobody can be told or heard: the run is broken
                break
            solved = sum(1 for st in self.state.values() if st.solved)
            if p.stop_solved is not None and solved >= p.stop_solved:
                break
            live = [i for i in range(self.n) if i not in self.dead]
            waiting = [i for i in live if not (i in self.state and self.state[i].done)]
            if not waiting:
                break
            if now > clock.limit:  # past the cap: wait only for nodes still getting on
                at = time.monotonic()
                if all(
                    not self.progress[i][1] and at - self.progress[i][2] > stall for i in waiting
                ):
                    break
        return self._now()

    def _pump(self, timeout: float) -> None:
        at = time.monotonic()
        if at - self.beat_at >= BEAT_S and self.ctl_pub is not None:
            self.beat_at = at
            self._put(self.ctl_pub, Beat())
        if at - self.watch_at >= WATCH_S:
            self._watch()
        try:
            item = self.q.get(timeout=timeout)
        except queue.Empty:
            return
        for _ in range(PUMP_BUDGET):
            try:
                self._handle(*item)
            except Exception:  # noqa: BLE001 - counted: nothing a node sends may end the run
                self.rejected[f"{item[0]}-error"] += 1
            try:
                item = self.q.get_nowait()
            except queue.Empty:
                break

    def _handle(self, channel: str, key: str, payload: bytes) -> None:
        # The sender is the key's (a node ACL lets node i put only on .../status/i), the
        # envelope's and the message's: any disagreement is a forgery, refused and counted.
        node = Keys.node_of(key)
        if node is None or node >= self.n:
            self.rejected[f"{channel}-key"] += 1
            return
        env = self.plane.open(channel, payload, self.rejected, node)
        if env is None:
            return
        msg = env.msg
        if isinstance(msg, Status) and msg.t > self._now() + self.ahead:
            self.rejected["status-time"] += 1  # a time the run's clock has not reached
        elif isinstance(msg, Status) and msg.node == node:
            at = time.monotonic()
            first = self.beats.beat(node, at)
            now = self._now() if self.t0 is not None else None
            with self.lock:  # a readiness, or a node back under way (lives.py)
                go = self.lives.heard(node, msg, first, self.slots, self.alive, now, at)
            if go:
                self._put(self.ctl_pub, Go(t0=self.t0, period=self.plan.period))
            if msg.node not in self.dead:
                self.statuses.take(msg, time.monotonic())
        elif isinstance(msg, Leave) and msg.node == node:
            with self.lock:
                self.lives.leaves(node, msg.reason, self._now(), self.state, self.events)
        elif isinstance(msg, Report) and msg.report.node == node:
            self.book.take(node, msg.report)
        else:
            self.rejected[f"{channel}-source"] += 1

    def _check_nodes(self) -> None:
        if self.stopping:
            return
        now, at = self._now(), time.monotonic()
        if self.l.z.connect and at - self.router_checked_at > 0.5:
            self.router_checked_at = at
            self.beats.router(bool(self.s.info.routers_zid()), at)
        for i, proc in self.procs.items():
            if proc.exitcode is not None and i not in self.dead:
                self._died(i, now)
        testing = lambda i: i in self.state and self.state[i].testing  # noqa: E731
        for host in self.l.gone_hosts():  # its agent is gone: its nodes with it
            for i in self.placed.get(host, ()):
                if i not in self.dead:
                    self._died(i, now)
        for i, hung in list(self.beats.silent(at, self.procs, self.dead, testing)):
            if hung:
                self.hung.add(i)
            self._died(i, now)

    def _died(self, node: int, now: float) -> None:
        with self.lock:  # join answers read `dead` on zenoh threads
            self.lives.died(node, now, self.state, self.events)

    def _cleanup(self) -> None:
        self.stopping = True
        try:
            if self.ctl_pub is not None:
                self.ctl_pub.put(self._seal(Stop()))
        except Exception:  # noqa: BLE001 - the session may already be gone
            pass
        end_processes(self.processes, _STOP_S)
        for d in reversed(self.decls):
            try:
                d.undeclare()
            except Exception:  # noqa: BLE001 - undeclare what can be
                pass
