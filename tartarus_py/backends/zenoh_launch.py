"""The zenoh backend's launcher and topology controller (DESIGN.md §3, §4).

`ZenohLauncher` opens one session for a whole sweep: a router on a free loopback port (or a
client of the router given by --connect). For each run it serves the run's spec and topology
(queryables, for late joiners), starts one node process per node (forkserver, with zenoh,
numpy and the node module preloaded; the forkserver is started before any session is open),
waits for every node's liveliness token, sends `go`, publishes each topology epoch one epoch
ahead on the wall clock, follows the nodes' status to see convergence, then quiesces, collects
every node's counters and stops them. A node process that dies is seen through liveliness (and
its exit code), recorded with the iPkts it held, and the run goes on. On any exit, every child
is joined or killed within a bounded time and every declaration is undone.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import queue
import secrets
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from multiprocessing import forkserver
from typing import Any

import zenoh

from tartarus_py import __version__
from tartarus_py.accounting import Accounting
from tartarus_py.analysis.metrics import convergence, needed
from tartarus_py.backends.zenoh_node import NodeArgs
from tartarus_py.backends.zenoh_node import main as node_main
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
from tartarus_py.emulate import RunSeeds, build_topology
from tartarus_py.keys import Keys
from tartarus_py.messages import KINDS
from tartarus_py.zsession import (
    ZenohError,
    client_config,
    direct,
    open_session,
    router_config,
    router_locators,
    swarm_key,
)

__all__ = ["ZenohLauncher"]

_PRELOAD = [
    "zenoh",
    "numpy",
    "msgspec",
    "networkx",
    "tartarus_py.backends.zenoh_node",
    "tartarus_py.backends._forkserver_freeze",
]
_STOP_S = 5.0
AHEAD = 3  # every child is joined or killed within this after a run ends
_START_LEAD_S = 0.1


def _context() -> Any:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(_PRELOAD)
        return ctx
    return mp.get_context("spawn")


class ZenohLauncher:
    """One zenoh session for a sweep; `run(spec)` runs one emulation and returns its row."""

    def __init__(self, z: ZenohSettings) -> None:
        self.z = z
        self.session: zenoh.Session | None = None
        self.endpoint = ""
        self.key = swarm_key(z)

    def __enter__(self) -> ZenohLauncher:
        self.ctx = _context()
        if self.ctx.get_start_method() == "forkserver":
            forkserver.ensure_running()  # before any session exists in this process
        if self.z.connect:
            self.endpoint = self.z.connect
            self.session = open_session(
                client_config(self.z, self.endpoint, user=self.z.user, password=self.z.password),
                joining=self.endpoint,
            )
        else:
            self.session = open_session(router_config(self.z))
            self.endpoint = self._local_endpoint(router_locators(self.session))
        return self

    def _local_endpoint(self, locators: list[str]) -> str:
        proto = self.z.listen.split("/", 1)[0]
        for loc in locators:
            if loc.startswith(proto + "/"):
                return loc
        if not locators:
            raise ZenohError("the zenoh router listens nowhere")
        return locators[0]

    def __exit__(self, *exc: object) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None

    def run(self, spec: RunSpec) -> dict[str, Any]:
        return _Run(self, spec).execute()


class _Run:
    def __init__(self, launcher: ZenohLauncher, spec: RunSpec) -> None:
        self.l = launcher
        self.s: zenoh.Session = launcher.session
        self.spec = spec
        self.p = spec.params
        self.n = spec.nodes
        self.run_id = f"n{spec.nodes}-{spec.scheme}{spec.ipkts}-r{spec.run}-{secrets.token_hex(4)}"
        self.keys = Keys(self.run_id)
        self.key = launcher.key or secrets.token_bytes(32)
        self.ctl = Codec(self.key, ControlEnvelope)
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        self.lock = threading.Lock()
        self.topology = build_topology(spec, RunSeeds(spec))
        self.epochs: dict[int, Epoch] = {}
        self.procs: list[Any] = []
        self.decls: list[Any] = []
        self.alive: set[int] = set()
        self.dead: dict[int, float] = {}
        self.state: dict[int, Status] = {}
        self.events: list[tuple[float, int, bool]] = []
        self.reports: dict[int, Report] = {}
        self.rejected: Counter[str] = Counter()
        self.stopping = False

    # --- control plane ---------------------------------------------------------------------

    def _seal(self, msg: Any) -> bytes:
        return self.ctl.seal(ControlEnvelope(CONTROLLER, msg))

    def _add_epoch(self) -> Epoch:
        e = len(self.epochs)
        if e:
            self.topology.advance()
        ep = Epoch(epoch=e, adj=[list(a) for a in self.topology.adj])
        with self.lock:
            self.epochs[e] = ep
        return ep

    def _serve_topo(self, query: Any) -> None:
        with self.lock:
            recent = [self.epochs[k] for k in sorted(self.epochs)[-(AHEAD + 2) :]]
        query.reply(self.keys.topo, self._seal(Epochs(epochs=recent)))

    def _serve_spec(self, query: Any) -> None:
        query.reply(self.keys.spec, self._seal(Spec(spec=self.spec)))

    def _declare(self) -> None:
        s, k, put = self.s, self.keys, self.q.put
        for _ in range(1 + AHEAD):  # epochs are published AHEAD epochs in advance
            self._add_epoch()
        self.ctl_pub = s.declare_publisher(k.ctl, congestion_control=zenoh.CongestionControl.BLOCK)
        self.topo_pub = s.declare_publisher(
            k.topo, congestion_control=zenoh.CongestionControl.BLOCK
        )
        self.decls += [
            self.ctl_pub,
            self.topo_pub,
            s.declare_queryable(k.topo, self._serve_topo),
            s.declare_queryable(k.spec, self._serve_spec),
            s.declare_subscriber(
                k.status_all, direct(lambda x: put(("status", x.payload.to_bytes())))
            ),
            s.declare_subscriber(
                k.report_all, direct(lambda x: put(("report", x.payload.to_bytes())))
            ),
            s.liveliness().declare_subscriber(
                k.alive_all,
                direct(lambda x: put(("alive", (str(x.key_expr), x.kind)))),
                history=True,
            ),
            s.liveliness().declare_token(k.controller),
        ]

    # --- the run -----------------------------------------------------------------------------

    def execute(self) -> dict[str, Any]:
        t_start = time.perf_counter()
        try:
            self._declare()
            self._start_nodes()
            launch_s = time.perf_counter() - t_start
            end_t = self._drive()
            self._finish()
            return self._row(end_t, launch_s, time.perf_counter() - t_start)
        finally:
            self._cleanup()

    def _start_nodes(self) -> None:
        z = self.l.z
        user = z.node_user or z.user
        password = z.node_password or (z.password if not z.node_user else "")
        self.procs = [
            self.ctx_process(NodeArgs(self.l.endpoint, self.run_id, i, self.key, z, user, password))
            for i in range(self.n)
        ]
        # Each start() waits for the forkserver to report the new pid; a few at a time overlap
        # that wait with the forking (100 nodes: 1.4-1.7 s serially).
        with ThreadPoolExecutor(max_workers=4) as pool:
            list(pool.map(lambda proc: proc.start(), self.procs))
        deadline = time.monotonic() + z.launch_timeout
        while len(self.alive) < self.n:
            self._pump(0.05)
            for i, proc in enumerate(self.procs):
                if proc.exitcode is not None and i not in self.alive:
                    raise ZenohError(
                        f"node process {i} exited at start-up (exit code "
                        f"{proc.exitcode}); see its message above"
                    )
            if time.monotonic() > deadline:
                raise ZenohError(
                    f"only {len(self.alive)} of {self.n} nodes came alive within "
                    f"{z.launch_timeout:g} s"
                )

    def ctx_process(self, args: NodeArgs) -> Any:
        return self.l.ctx.Process(
            target=node_main, args=(args,), daemon=True, name=f"tartarus-node-{args.node}"
        )

    def _drive(self) -> float:
        p = self.p
        self.t0 = time.time() + _START_LEAD_S
        self.ctl_pub.put(self._seal(Go(t0=self.t0, period=p.period)))
        need = needed(self.n, p.solved_share)
        limit = p.iterations * (1.0 + p.jitter) + 3.0  # iterations: past it, a run is over
        while True:
            now = (time.time() - self.t0) / p.period
            # Epoch e starts at e·R; publish e+AHEAD when e starts, so that a node whose queue
            # lags still subscribes to its new neighbours before they send to it.
            while now >= (len(self.epochs) - AHEAD) * p.rewire_every:
                self.topo_pub.put(self._seal(self._add_epoch()))
            self._pump(0.01)
            self._check_processes(now)
            solved = sum(1 for st in self.state.values() if st.solved)
            if p.until == "converged" and solved >= need:
                break
            live = [i for i in range(self.n) if i not in self.dead]
            if all(i in self.state and self.state[i].done for i in live):
                break
            if now > limit:
                break
        return (time.time() - self.t0) / p.period

    def _finish(self) -> None:
        p = self.p
        self.ctl_pub.put(self._seal(Quiesce()))
        # Every node confirms it sends no more; then frames in flight arrive (and are counted)
        # before the counters are asked for, so nothing is half-counted at the end of a run.
        deadline = time.monotonic() + _STOP_S
        while time.monotonic() < deadline:
            live = [i for i in range(self.n) if i not in self.dead]
            if all(i in self.state and self.state[i].quiesced for i in live):
                break
            self._pump(0.02)
            self._check_processes((time.time() - self.t0) / p.period)
        self._pump_for(max(0.3, 3 * p.period))
        self.ctl_pub.put(self._seal(Collect()))
        deadline = time.monotonic() + _STOP_S
        while time.monotonic() < deadline:
            if all(i in self.reports for i in range(self.n) if i not in self.dead):
                break
            self._pump(0.02)
            self._check_processes((time.time() - self.t0) / p.period)

    def _pump_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._pump(min(0.02, max(0.0, end - time.monotonic())))

    def _pump(self, timeout: float) -> None:
        try:
            item = self.q.get(timeout=timeout)
        except queue.Empty:
            return
        while item is not None:
            self._handle(*item)
            try:
                item = self.q.get_nowait()
            except queue.Empty:
                item = None

    def _handle(self, kind: str, payload: Any) -> None:
        if kind == "alive":
            key, sample_kind = payload
            node = Keys.node_of(key)
            if node is None:
                return
            if sample_kind == zenoh.SampleKind.PUT:
                self.alive.add(node)
            elif not self.stopping and node not in self.dead:
                self._died(node, self._now())
            return
        try:
            env = self.ctl.decode(payload)
        except Rejected as exc:
            self.rejected["control-" + exc.reason] += 1
            return
        msg = env.msg
        if isinstance(msg, Status) and env.src == msg.node < self.n:
            if msg.node not in self.dead:
                self.state[msg.node] = msg
                self.events.append((msg.t, msg.node, msg.solved))
        elif isinstance(msg, Report) and env.src == msg.node < self.n:
            self.reports[msg.node] = msg

    def _now(self) -> float:
        return (time.time() - self.t0) / self.p.period if hasattr(self, "t0") else 0.0

    def _check_processes(self, now: float) -> None:
        for i, proc in enumerate(self.procs):
            if proc.exitcode is not None and i not in self.dead and not self.stopping:
                self._died(i, now)

    def _died(self, node: int, now: float) -> None:
        self.dead[node] = now
        if node in self.state:  # a dead node holds no solution any more
            last = self.state[node]
            if last.solved:
                self.events.append((round(now, 6), node, False))
            self.state[node] = Status(
                node=node, t=now, solved=False, residents=last.residents, done=True, quiesced=True
            )

    def _cleanup(self) -> None:
        self.stopping = True
        try:
            if hasattr(self, "ctl_pub"):
                self.ctl_pub.put(self._seal(Stop()))
        except Exception:  # noqa: BLE001 - the session may already be gone
            pass
        started = [proc for proc in self.procs if proc.pid is not None]
        deadline = time.monotonic() + _STOP_S
        for proc in started:
            proc.join(max(0.0, deadline - time.monotonic()))
        for proc in started:
            if proc.is_alive():
                proc.terminate()
        for proc in started:
            proc.join(1.0)
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)
        for d in reversed(self.decls):
            try:
                d.undeclare()
            except Exception:  # noqa: BLE001 - undeclare what can be
                pass

    # --- results -------------------------------------------------------------------------------

    def _curve(self) -> list[list[float]]:
        solved = {i: False for i in range(self.n)}
        curve: list[list[float]] = [[0.0, 0]]
        for t, node, s in sorted(self.events):
            if solved[node] != s:
                solved[node] = s
                count = sum(solved.values())
                if t == curve[-1][0]:
                    curve[-1][1] = count
                else:
                    curve.append([t, count])
        return curve

    def _row(self, end_t: float, launch_s: float, wall_s: float) -> dict[str, Any]:
        p, n = self.p, self.n
        by_kind = {
            k: {"sends": 0, "receives": 0, "bytes_sent": 0, "bytes_received": 0} for k in KINDS
        }
        rejected = Counter(self.rejected)
        evaluations = migrations = hellos = undeliverable = 0
        for rep in self.reports.values():
            for k, (s, r, bs, br) in rep.by_kind.items():
                if k in by_kind:
                    by_kind[k]["sends"] += s
                    by_kind[k]["receives"] += r
                    by_kind[k]["bytes_sent"] += bs
                    by_kind[k]["bytes_received"] += br
            rejected.update(rep.rejected)
            evaluations += rep.evaluations
            migrations += rep.migrations
            hellos += rep.hello_rounds
            undeliverable += rep.undeliverable
        sends = sum(v["sends"] for v in by_kind.values())
        receives = sum(v["receives"] for v in by_kind.values())
        bytes_sent = sum(v["bytes_sent"] for v in by_kind.values())
        bytes_received = sum(v["bytes_received"] for v in by_kind.values())
        curve = self._curve()
        metrics = convergence(curve, n, p.solved_share)
        end = metrics["t90"] if (p.until == "converged" and not metrics["censored"]) else end_t
        return {
            "nodes": n,
            "scheme": self.spec.scheme,
            "ipkts": self.spec.ipkts,
            "run": self.spec.run,
            "seed": self.spec.seed,
            "run_seed": self.spec.run_seed,
            "backend": "zenoh",
            **dataclasses.asdict(p),
            **metrics,
            "gamma": (sends + receives) / n,
            "sends": sends,
            "receives": receives,
            "bytes": bytes_sent,
            "bytes_received": bytes_received,
            "energy_j": Accounting.energy_j(
                bytes_sent, bytes_received, e_elec=p.e_elec, e_amp=p.e_amp, distance_m=p.distance_m
            ),
            "by_kind": by_kind,
            "end_time": round(end, 6),
            "evaluations": evaluations,
            "epochs": len(self.epochs) - 1,
            "migrations": migrations,
            "hello_rounds": hellos,
            "undeliverable": undeliverable,
            "rejected": dict(sorted(rejected.items())),
            "solved_final": sum(1 for st in self.state.values() if st.solved),
            "dead_nodes": sorted(self.dead),
            "ipkts_lost": sum(self.state[i].residents for i in self.dead if i in self.state),
            "reports_missing": sorted(i for i in range(n) if i not in self.reports),
            "cpu_s_per_node": round(
                sum(r.cpu_s for r in self.reports.values()) / max(1, len(self.reports)), 4
            ),
            "run_id": self.run_id,
            "launch_s": round(launch_s, 4),
            "curve": curve,
            "wall_s": round(wall_s, 4),
            "version": __version__,
        }
