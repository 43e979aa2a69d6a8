"""The embedded backend: every node of an experiment in one process, simpy virtual time.

Time is counted in iterations. Each node iterates with its own jitter (1 ± jitter, drawn per
iteration from the node's timing stream), after a random start phase in [0, 1). A message is
delivered after `latency` to the neighbours the sender had *when it sent*; the frame is the
codec's real bytes, decoded (MAC and schema checked) at delivery. After `quiesce()` no node
starts an iteration or sends anything, while messages already in flight are still delivered and
counted, so no transmission is half-counted at the end of a run. The backend follows the
nodes' solved state and quiesces once `plan.stop_solved` nodes are solved.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import simpy

from tartarus_py.core.accounting import Accounting
from tartarus_py.core.clock import IterationClock
from tartarus_py.core.experiment import Experiment, build_topology
from tartarus_py.core.interpreter import Interpreter, Trace
from tartarus_py.core.node import Traced, ipkt_host
from tartarus_py.core.record import RunRecord, node_report
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.core.trace import Recorder, RunTrace

__all__ = ["SimBackend"]


class SimBackend:
    """Builds every node of `experiment` and drives them; `run()` returns the RunRecord.
    `local(i)` gives node i's local settings (default {}); `trace` sees every transmission;
    with `record` the run's trace (core/trace.py) is kept and returned in the record."""

    def __init__(
        self,
        experiment: Experiment,
        *,
        local: Callable[[int], Mapping[str, Any]] | None = None,
        trace: Trace | None = None,
        record: bool = False,
    ) -> None:
        t0 = time.perf_counter()
        self.experiment = experiment
        self.plan = plan = experiment.plan
        seeds = RunSeeds(plan.run_seed, plan.nodes)
        self.nodes: list[Any] = []
        try:
            for i in range(plan.nodes):
                self.nodes.append(experiment.build_node(i, seeds, local(i) if local else {}))
        except BaseException:
            self.close()  # the bodies of the robots built so far stop
            raise
        self.topology = build_topology(plan, seeds)
        wire = experiment.wire
        self.recorder = rec = Recorder(wire.kinds) if record else None
        if rec is not None:
            rec.epoch(0.0, self.topology.adj)
            for node in self.nodes:
                # A robot's trainer reports each control step (experiments/robots/node.py).
                if isinstance(node, Traced):
                    node.record_to(rec)
        self.codec = wire.codec(seeds.swarm_key())
        self.acc = Accounting(plan.nodes, plan.counting, wire.kinds)
        self.timing = [np.random.default_rng(s) for s in seeds.timing]
        self.env = simpy.Environment()
        self.interp = Interpreter(
            dict(enumerate(self.nodes)),
            self.codec,
            self.acc,
            wire.kind_of,
            self,
            on_change=self._changed,
            trace=trace,
            recorder=rec,
        )
        self.quiesced = False
        self.finished = 0
        self.end_time = 0.0
        self._solved = [n.solved for n in self.nodes]
        self.count = sum(self._solved)
        self.curve: list[list[float]] = [[0.0, self.count]]
        if rec is not None:
            for i, s in enumerate(self._solved):
                if s:
                    rec.solved(0.0, i, True)
        self.launch_s = time.perf_counter() - t0

    # --- Port: what the interpreter asks of a driver -------------------------------------------

    def now(self) -> float:
        return self.env.now

    def links(self, node: int) -> tuple[int, tuple[int, ...], frozenset[int]]:
        return self.topology.links[node]

    def send(
        self, src: int, dsts: tuple[int, ...], frame: bytes, broadcast: bool, prompt: bool
    ) -> None:
        self.deliver(src, dsts, frame, self.plan.latency)

    def set_timer(self, node: int, delay: float, event: Any) -> None:
        ev = self.env.timeout(delay)
        ev.callbacks.append(lambda _ev: self.interp.timer(node, event))

    def deliver(self, src: int, dsts: tuple[int, ...], frame: bytes, delay: float) -> None:
        """Put `frame` on the links to `dsts`; it arrives after `delay` (tests inject here)."""
        ev = self.env.timeout(delay)
        ev.callbacks.append(lambda _ev: self.interp.deliver(frame, dsts, src))

    # --- driving -------------------------------------------------------------------------------

    def run(self) -> RunRecord:
        """Run until every node reached the cap or the run quiesced; then close the nodes
        (a robot's body stops; what a node learnt stays readable)."""
        t0, cpu0, started = time.perf_counter(), time.process_time(), time.time()
        try:
            stop = self.plan.stop_solved
            if stop is not None and self.count >= stop:
                self.quiesce()
            env = self.env
            for i in range(len(self.nodes)):
                env.process(self._node(i))
            env.process(self._rewire())
            env.run()
            return self._record(started, time.perf_counter() - t0, time.process_time() - cpu0)
        finally:
            self.close()

    def close(self) -> None:
        """Close every node built (each on its own: one failing does not keep the rest)."""
        errors = []
        for node in self.nodes:
            try:
                node.close()
            except Exception as exc:  # noqa: BLE001 - closed the others, raised below
                errors.append(exc)
        if errors:
            raise errors[0]

    def quiesce(self) -> None:
        if not self.quiesced:
            self.quiesced = True
            self.interp.active = False
            self.end_time = self.env.now

    def _node(self, i: int):
        env, interp = self.env, self.interp
        clock = IterationClock(self.timing[i], self.plan.jitter, self.plan.iterations)
        yield env.timeout(clock.phase)
        if self.quiesced:
            return
        interp.start(i)
        for _ in range(self.plan.iterations):
            yield env.timeout(clock.interval())  # waited here: simpy keeps the time
            if self.quiesced:
                return
            interp.iterate(i)
        interp.done(i)
        self.finished += 1
        if self.finished == len(self.nodes):
            self.quiesce()

    def _rewire(self):
        while True:
            yield self.env.timeout(self.plan.rewire_every)
            if self.quiesced:
                return
            self.topology.advance()
            if self.recorder is not None:
                self.recorder.epoch(self.env.now, self.topology.adj)

    def _changed(self, i: int) -> None:
        s = self.nodes[i].solved
        if s != self._solved[i]:
            self._solved[i] = s
            self.count += 1 if s else -1
            self.curve.append([round(self.env.now, 6), self.count])
            if self.recorder is not None:
                self.recorder.solved(self.env.now, i, s)
            stop = self.plan.stop_solved
            if stop is not None and self.count >= stop:
                self.quiesce()

    def _record(self, started: float, wall_s: float, cpu_s: float) -> RunRecord:
        undeliverable = self.interp.undeliverable
        return RunRecord(
            backend="sim",
            nodes=len(self.nodes),
            kinds=self.acc.kinds,
            reports={
                n.id: node_report(n, self.acc, undeliverable=undeliverable[n.id])
                for n in self.nodes
            },
            curve=self.curve,
            end_time=self.end_time,
            epochs=self.topology.epoch,
            solved_final=sum(n.solved for n in self.nodes),
            rejected=dict(self.interp.rejected),
            ipkts_held={
                n.id: list(host.hosted_ids)
                for n in self.nodes
                if (host := ipkt_host(n)) is not None and host.hosted_ids
            },
            started=started,
            launch_s=self.launch_s,
            wall_s=wall_s,
            cpu_s=cpu_s,
            trace=None
            if self.recorder is None
            else RunTrace(self.recorder.part(), self.recorder.epochs),
        )
