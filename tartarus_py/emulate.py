"""One emulation run of the sharing experiment: build the swarm, drive it, measure it.

A run is fully determined by its `RunSpec` (size, scheme, iPkt count, derived seed and
parameters); `run_one` returns the runs.jsonl row with every parameter and metric.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tartarus_py import __version__
from tartarus_py.accounting import Accounting
from tartarus_py.agents.es import OnlineES
from tartarus_py.agents.social import Learner
from tartarus_py.analysis.metrics import convergence, needed
from tartarus_py.backends.sim import SimBackend, Trace
from tartarus_py.codec import Codec
from tartarus_py.config import RunParams, RunSpec
from tartarus_py.ipm.host import IPktHost
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.node import BroadcastNode, IPMNode
from tartarus_py.scenarios.orgate import MAX_FITNESS, N_WEIGHTS, OrGate
from tartarus_py.topology import Topology

__all__ = [
    "RunSeeds",
    "RunSpec",
    "Swarm",
    "build_node",
    "build_swarm",
    "build_topology",
    "ipkt_hosts",
    "run_one",
]


def run_seed(seed: int, nodes: int, run: int) -> int:
    """The derived seed of run `run` at size `nodes`. Schemes share it: paired comparisons on the
    same topology schedule, initial controllers and timing."""
    return int(np.random.SeedSequence([seed, nodes, run]).generate_state(2, np.uint64)[0] >> 1)


@dataclass
class Swarm:
    nodes: list[Any]
    topology: Topology
    accounting: Accounting
    codec: Codec
    timing: list[np.random.Generator]

    def backend(
        self,
        p: RunParams,
        *,
        on_solved: Callable[[float, int, bool], None] | None = None,
        trace: Trace | None = None,
    ) -> SimBackend:
        """The sim backend that drives this swarm with the run's timing parameters."""
        return SimBackend(
            self.nodes,
            self.topology,
            self.accounting,
            self.codec,
            self.timing,
            iterations=p.iterations,
            rewire_every=p.rewire_every,
            latency=p.latency,
            jitter=p.jitter,
            on_solved=on_solved,
            trace=trace,
        )


class RunSeeds:
    """The independent random streams of one run, all spawned from its derived seed.

    Any process can rebuild them: a zenoh node process builds only its own node from them.
    """

    def __init__(self, spec: RunSpec) -> None:
        topo, place, key, nodes, timing = np.random.SeedSequence(spec.run_seed).spawn(5)
        self.topology, self.placement, self.key = topo, place, key
        self.nodes = nodes.spawn(spec.nodes)
        self.timing = timing.spawn(spec.nodes)

    def swarm_key(self) -> bytes:
        return bytes(self.key.generate_state(8, np.uint32).view(np.uint8))


def ipkt_hosts(spec: RunSpec, seeds: RunSeeds) -> list[int]:
    """Where each iPkt starts: x distinct random nodes (DESIGN.md §7)."""
    if spec.scheme != "ipkt":
        return []
    place = np.random.default_rng(seeds.placement)
    return [int(h) for h in place.choice(spec.nodes, size=spec.ipkts, replace=False)]


def build_node(spec: RunSpec, i: int, seeds: RunSeeds, registry: ProgramRegistry) -> Any:
    """Node i's logic, with its initial controller and, if it is a start host, its iPkts."""
    p = spec.params
    task = OrGate(p.tolerance)
    rng = np.random.default_rng(seeds.nodes[i])
    w = rng.uniform(-p.init_range, p.init_range, N_WEIGHTS)
    fitness, solved = task.evaluate(w)
    es = OnlineES(
        w,
        fitness,
        solved,
        p.sigma0,
        p.sigma_min,
        p.sigma_max,
        p.weight_bound,
        blend=p.reeval == "blend",
    )
    if spec.scheme == "bcast":
        learner = Learner(
            es,
            task.evaluate,
            rng,
            p_reeval=p.p_reeval,
            p_social=p.p_social,
            inbox_size=p.inbox_size,
        )
        return BroadcastNode(i, learner, share_fitness=p.share_threshold * MAX_FITNESS)
    if spec.scheme != "ipkt":
        raise ValueError(f"unknown scheme {spec.scheme!r}")
    learner = Learner(es, task.evaluate, rng, p_reeval=p.p_reeval)
    program_params = {
        "dwell": p.dwell,
        "max_dwell": p.max_dwell,
        "trigger_fitness": p.trigger_fitness * MAX_FITNESS,
    }
    host = IPktHost(
        i, learner, registry, rng, program_params=program_params, hello_timeout=p.hello_timeout
    )
    node = IPMNode(i, learner, host)
    for ipkt_id, host_id in enumerate(ipkt_hosts(spec, seeds)):
        if host_id == i:
            host.launch(ipkt_id, p.policy, 0.0)
    return node


def build_topology(spec: RunSpec, seeds: RunSeeds) -> Topology:
    p = spec.params
    return Topology(
        spec.nodes,
        np.random.default_rng(seeds.topology),
        max_degree=p.max_degree,
        rewire=p.rewire,
        fraction=p.rewire_fraction,
    )


def build_swarm(spec: RunSpec) -> Swarm:
    """Nodes, topology, accounting and codec for a run, all drawn from the run's seed."""
    seeds = RunSeeds(spec)
    registry = ProgramRegistry.builtin()
    nodes = [build_node(spec, i, seeds, registry) for i in range(spec.nodes)]
    timing = [np.random.default_rng(s) for s in seeds.timing]
    return Swarm(
        nodes,
        build_topology(spec, seeds),
        Accounting(spec.nodes, spec.params.counting),
        Codec(seeds.swarm_key()),
        timing,
    )


def run_one(
    spec: RunSpec, trace: Trace | None = None, swarm: Swarm | None = None
) -> dict[str, Any]:
    """Run one emulation on the sim backend and return its results row. Tests may pass the
    `swarm` (from `build_swarm(spec)`) to look at its nodes, and a `trace` of transmissions."""
    if spec.backend != "sim":
        raise ValueError(f"backend {spec.backend!r} is not available")
    t0 = time.perf_counter()
    p = spec.params
    swarm = build_swarm(spec) if swarm is None else swarm
    n = spec.nodes
    need = needed(n, p.solved_share)
    count = sum(node.solved for node in swarm.nodes)
    curve: list[list[float]] = [[0.0, count]]
    backend: SimBackend

    def on_solved(now: float, i: int, solved: bool) -> None:
        nonlocal count
        count += 1 if solved else -1
        curve.append([round(now, 6), count])
        if p.until == "converged" and count >= need:
            backend.quiesce()

    backend = swarm.backend(p, on_solved=on_solved, trace=trace)
    if p.until == "converged" and count >= need:
        backend.quiesce()
    end_time = backend.run()
    return _row(spec, swarm, backend, curve, end_time, time.perf_counter() - t0)


def _row(
    spec: RunSpec, swarm: Swarm, backend: SimBackend, curve: list, end_time: float, wall_s: float
) -> dict[str, Any]:
    p = spec.params
    n = spec.nodes
    totals = swarm.accounting.totals()
    rejected = Counter(backend.rejected)
    for node in swarm.nodes:
        rejected.update(node.rejected)
    hosts = [node.host for node in swarm.nodes if hasattr(node, "host")]
    row: dict[str, Any] = {
        "nodes": n,
        "scheme": spec.scheme,
        "ipkts": spec.ipkts,
        "run": spec.run,
        "seed": spec.seed,
        "run_seed": spec.run_seed,
        "backend": spec.backend,
        **dataclasses.asdict(p),
        **convergence(curve, n, p.solved_share),
        "gamma": (totals["sends"] + totals["receives"]) / n,
        "sends": totals["sends"],
        "receives": totals["receives"],
        "bytes": totals["bytes_sent"],
        "bytes_received": totals["bytes_received"],
        "energy_j": Accounting.energy_j(
            totals["bytes_sent"],
            totals["bytes_received"],
            e_elec=p.e_elec,
            e_amp=p.e_amp,
            distance_m=p.distance_m,
        ),
        "by_kind": swarm.accounting.by_kind(),
        "end_time": round(end_time, 6),
        "evaluations": sum(node.learner.evaluations for node in swarm.nodes),
        "epochs": swarm.topology.epoch,
        "migrations": sum(h.migrations for h in hosts),
        "hello_rounds": sum(h.hellos for h in hosts),
        "undeliverable": backend.undeliverable,
        "rejected": dict(sorted(rejected.items())),
        "solved_final": sum(node.solved for node in swarm.nodes),
        "curve": curve,
        "wall_s": round(wall_s, 4),
        "version": __version__,
    }
    return row
