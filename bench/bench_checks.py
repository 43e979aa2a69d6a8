"""What issue 21's checks cost (its bound: 5 % CPU per node-iteration), in one process.

A node's frames are checked as before (the codec's wider `except` and the handlers' `try`
cost nothing until something is raised). What is new per run: the controller checks each
report (bounded JSON, the experiment's schema: core/experiment.py `result_problem`), and a
host checks each arriving iPkt (ipm/host.py `foreign`). Both are timed here and divided by
the CPU time of the same runs, measured in this process: the ratio is the checks' share.
On zenoh a host checks an arriving iPkt twice (at the door, before the frame counts as
received, and again as the host takes it), and each row checks migrations against hops.

`--zenoh-base DIR` adds the whole-node figure: pairs of the same zenoh run (40 nodes, iPkts)
from this tree and from the code before issue 21 installed in DIR (pip install --no-deps
--target DIR), alternating, and the median ratio of the nodes' own CPU per node-iteration
(`cpu_us_per_iteration` in the rows).
Run: .venv/bin/python bench/bench_checks.py [--zenoh-base /tmp/basepkgs --pairs 5]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from types import SimpleNamespace

from tartarus_py.backends.sim import SimBackend
from tartarus_py.config import LearnParams, RunParams
from tartarus_py.core.experiment import result_problem
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.experiments.robots.experiment import LearningRobots, LearnSpec, resolve
from tartarus_py.experiments.rows import counter_problems, hop_problems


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
    spec = RunSpec.make(nodes, "ipkt", ipkts, params=RunParams(until="cap", iterations=iterations))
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
    t = time.process_time()
    for _ in range(200):
        assert hop_problems(record, iterations) == [] and counter_problems(record) == []
    rows = (time.process_time() - t) / 200
    checks = 2 * per_check * migrations + _reports(exp, record) + rows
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
    exp = LearningRobots(LearnSpec.make(p, "immune"))
    record, cpu = _run(exp)
    checks = _reports(exp, record, repeat=5)
    print(
        f"robots {scenario} K={robots}, {iterations} iterations: run {cpu:.3f} s CPU; "
        f"{robots} report checks {checks * 1e3:.2f} ms = {checks / cpu:.4f} x the run"
    )


def _zenoh_cpu(cmd: list[str], env: dict[str, str], out: str) -> float:
    args = ["emulate", "--backend", "zenoh", "--nodes", "40", "--schemes", "ipkt"]
    args += ["--ipkts", "4", "--runs", "1", "--until", "cap", "--iterations", "150"]
    shutil.rmtree(out, ignore_errors=True)
    done = subprocess.run([*cmd, "-m", "tartarus_py", *args, "--quiet", "--out", out],
                          env=env, capture_output=True, text=True, timeout=600,
                          cwd=os.path.dirname(out))  # fmt: skip
    assert done.returncode == 0, done.stderr
    (row,) = [json.loads(line) for line in open(f"{out}/runs.jsonl")]
    assert row["complete"], row["incomplete"]
    return row["cpu_us_per_iteration"]


def zenoh(base: str, pairs: int) -> None:
    """Node CPU per node-iteration, this tree against the code before issue 21, in turn."""
    site_dir = next(p for p in sys.path if p.endswith("site-packages"))
    env_base = {**os.environ, "PYTHONPATH": f"{base}:{site_dir}"}
    ratios = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(pairs):
            after = _zenoh_cpu([sys.executable], dict(os.environ), f"{tmp}/a{k}")
            before = _zenoh_cpu([sys.executable, "-S"], env_base, f"{tmp}/b{k}")
            ratios.append(after / before)
            print(f"  pair {k}: {after:.1f} us after, {before:.1f} us before")
    print(
        f"zenoh N=40 iPkt-4: node CPU per node-iteration after/before issue 21: "
        f"median {statistics.median(ratios):.3f} x over {pairs} pairs"
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--zenoh-base", default="", help="the code before, installed in this folder")
    ap.add_argument("--pairs", type=int, default=5)
    a = ap.parse_args()
    orgate()
    robots()
    if a.zenoh_base:
        zenoh(a.zenoh_base, a.pairs)
