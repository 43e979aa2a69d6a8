"""What issue 21's checks cost (its bound: 5 % CPU per node-iteration), in one process.

A node's frames are checked as before (the codec's wider `except` and the handlers' `try`
cost nothing until something is raised). What is new per run: the controller checks each
report (bounded JSON, the experiment's schema: core/experiment.py `result_problem`), and a
host checks each arriving iPkt (ipm/host.py `foreign`). Both are timed here and divided by
the CPU time of the same runs, measured in this process: the ratio is the checks' share.
Run: .venv/bin/python bench/bench_checks.py
"""

from __future__ import annotations

import time
from types import SimpleNamespace

from tartarus_py.backends.sim import SimBackend
from tartarus_py.config import LearnParams, RunParams
from tartarus_py.core.experiment import result_problem
from tartarus_py.core.seeds import run_seed
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.experiments.robots.experiment import LearningRobots, LearnSpec, resolve


def _run(exp):
    t = time.process_time()
    record = SimBackend(exp).run()
    return record, time.process_time() - t


def _reports(exp, record, repeat=20):
    t = time.process_time()
    for _ in range(repeat):
        for i, r in record.reports.items():
            assert result_problem(exp, i, r.result) is None
    return (time.process_time() - t) / repeat


def orgate(nodes=80, ipkts=16, iterations=200):
    spec = RunSpec(
        nodes,
        "ipkt",
        ipkts,
        0,
        0,
        run_seed(0, nodes, 0),
        RunParams(until="cap", iterations=iterations),
    )
    exp = OrGateSharing(spec)
    record, cpu = _run(exp)
    # A host with the run's conservation rules that holds no iPkt, so the check runs in full
    host = next(n.host for n in SimBackend(exp).nodes if not n.host.residents)
    # An iPkt path as long as the run's mean (migrations per iPkt), from id 0's first host
    # through node 1 to this host: the check walks all of it.
    hops = max(2, sum(r.migrations for r in record.reports.values()) // max(1, ipkts))
    first = host.first_hosts[0]
    path = [first, *((first + k) % nodes for k in range(1, hops - 1)), 1, host.id]
    seen = SimpleNamespace(id=0, hops=len(path) - 1, visited=path)  # what foreign() reads
    assert host.foreign(1, seen) is None
    reps = 20000
    t = time.process_time()
    for _ in range(reps):
        host.foreign(1, seen)
    per_check = (time.process_time() - t) / reps
    migrations = sum(r.migrations for r in record.reports.values())
    checks = per_check * migrations + _reports(exp, record)
    it = nodes * iterations
    print(
        f"orgate N={nodes} iPkt-{ipkts}, {iterations} iterations: run {cpu:.3f} s CPU "
        f"({cpu / it * 1e6:.1f} us per node-iteration); {migrations} iPkt checks "
        f"({per_check * 1e6:.2f} us each, paths of {len(path)}) and {nodes} report checks: "
        f"{checks * 1e3:.2f} ms = {checks / cpu:.4f} x the run"
    )


def robots(scenario="s2", robots=3, iterations=60):
    p = resolve(
        LearnParams(scenario=scenario, robots=robots, sharing="ipkt", iterations=iterations),
        "immune",
    )
    exp = LearningRobots(LearnSpec(p, "immune", 0, 0, run_seed(0, robots, 0)))
    record, cpu = _run(exp)
    checks = _reports(exp, record, repeat=5)
    print(
        f"robots {scenario} K={robots}, {iterations} iterations: run {cpu:.3f} s CPU; "
        f"{robots} report checks {checks * 1e3:.2f} ms = {checks / cpu:.4f} x the run"
    )


if __name__ == "__main__":
    orgate()
    robots()
