"""Benchmark of packed node processes (issue 23, point 2 and 4's figures): K nodes per OS
process (`--nodes-per-process K`) against one per node, in the same command, each against the
same run on the sim backend.

Parts (`--parts`, comma-separated):
- `k10`: 100 nodes b-cast at --period 0.02 (`--period`), K = 10 against K = 1 (alternating,
  `--pairs`): CPU per node-iteration, launch to all alive, peak PSS, max lag, complete, gamma
  against sim;
- `k50`: 1,000 nodes b-cast at --period 0.1 with K = 50: complete, gamma against sim, launch
  to all alive, peak PSS of every process of the run (the launcher's included);
- `hosts4`: 1,000 nodes b-cast at --period 0.2 over 4 host agents in network namespaces (each
  with its own router, chained to the controller's over a veth link; needs root), K = 50
  (`--hosts-nodes`, `--hosts-k`, `--hosts-period`, `--hosts-iterations` change them):
  complete, gamma against sim, wall time, and the controller's CPU per node-second (its load
  from 1,000 nodes' statuses and reports).
Run: .venv/bin/python bench/bench_packing.py [--parts k10,k50,hosts4] [--pairs 2] [--period 0.02]
    [--hosts-nodes 1000] [--hosts-k 50] [--hosts-period 0.2] [--hosts-iterations 100]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from bench_zenoh import _descendants, _pss_kb

from tartarus_py.config import RunParams, ZenohSettings
from tartarus_py.experiments import resolve
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.sweep import PRELOAD


def _peak_pss(stop: threading.Event, peak: dict) -> None:
    while not stop.wait(0.5):
        pids = _descendants(os.getpid())
        total = sum(_pss_kb(p) for p in pids) + _pss_kb(os.getpid())
        peak["kb"] = max(peak["kb"], total)


def _run(n: int, k: int, period: float, iterations: int, seed: int, pss: bool) -> dict:
    """One b-cast run of n nodes to the cap, K per process, with its peak PSS (MB)."""
    from tartarus_py.backends.zenoh.launcher import ZenohLauncher

    z = dataclasses.replace(ZenohSettings(), nodes_per_process=k, launch_timeout=120.0)
    p = RunParams(until="cap", iterations=iterations, period=period)
    spec = RunSpec.make(n, "bcast", run=seed, params=p)
    peak = {"kb": 0}
    stop = threading.Event()
    watcher = threading.Thread(target=_peak_pss, args=(stop, peak), daemon=True)
    with ZenohLauncher(z, resolve=resolve, preload=PRELOAD, nodes=n, sizes=[n]) as launcher:
        if pss:
            watcher.start()
        try:
            row = run_one(spec, runner=launcher.run)
        finally:
            stop.set()
            if pss:
                watcher.join()
    return {**row, "pss_mb": peak["kb"] / 1024, "sim": run_one(spec)}


def _say(label: str, r: dict) -> None:
    g, gs = r["gamma"], r["sim"]["gamma"]
    print(
        f"  {label}: complete {r['complete']}, processes {r['processes']}, CPU per "
        f"node-iteration {r['cpu_us_per_iteration']:.0f} us, launch {r['launch_s']:.2f} s, "
        f"peak PSS {r['pss_mb']:.0f} MB, max lag {r['max_lag']:.2f}, gamma {g} vs sim {gs} "
        f"({(g - gs) / gs * 100 if g and gs else float('nan'):+.1f} %)",
        flush=True,
    )


def k10(pairs: int, period: float) -> None:
    print(f"100 nodes, b-cast, --period {period:g}, 300 iterations: K = 10 against K = 1")
    ratios = []
    for seed in range(pairs):
        one = _run(100, 1, period, 300, seed, pss=True)
        ten = _run(100, 10, period, 300, seed, pss=True)
        _say(f"seed {seed} K=1 ", one)
        _say(f"seed {seed} K=10", ten)
        ratios.append(one["cpu_us_per_iteration"] / ten["cpu_us_per_iteration"])
    print(
        f"  CPU per node-iteration K=1 / K=10: median {statistics.median(ratios):.2f}x "
        f"({', '.join(f'{x:.2f}' for x in ratios)})"
    )


def k50() -> None:
    print("1,000 nodes, b-cast, --period 0.1, 100 iterations, K = 50")
    _say("K=50", _run(1000, 50, 0.1, 100, 0, pss=True))


def hosts4(
    nodes: int = 1000, k: int = 50, period: float = 0.2, iterations: int = 100, hosts: int = 4
) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from netns import hosted, in_ns, netns_reason

    print(
        f"{nodes:,} nodes, b-cast, --period {period:g}, {iterations} iterations, K = {k}, "
        f"over {hosts} namespaced hosts"
    )
    why = netns_reason()
    if why is not None:
        print(f"  skipped ({why})")
        return
    p = RunParams(until="cap", iterations=iterations, period=period)
    sim = run_one(RunSpec.make(nodes, "bcast", params=p))
    env = {**os.environ, "TARTARUS_SWARM_KEY": "5a" * 32}
    slots = -(-nodes // hosts)
    with tempfile.TemporaryDirectory() as out, hosted(hosts, slots, env) as (ctl, _, at, _):
        args = [
            "emulate", "--backend", "zenoh", "--connect", at, "--hosts", str(hosts),
            "--nodes", str(nodes), "--nodes-per-process", str(k), "--period", str(period),
            "--runs", "1", "--schemes", "bcast", "--until", "cap", "--iterations",
            str(iterations), "--launch-timeout", "120", "--quiet", "--out", out,
        ]  # fmt: skip
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = in_ns(ctl, *args, env=env)
        _, err = proc.communicate(timeout=900)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            print(f"  failed (exit {proc.returncode}): {err.strip()[-2000:]}")
            return
        row = json.loads((Path(out) / "runs.jsonl").read_text().splitlines()[0])
    # `ip netns exec` execs the controller, so the children's rusage is its CPU alone.
    ctl_cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    run_s = iterations * period
    g, gs = row["gamma"], sim["gamma"]
    print(
        f"  complete {row['complete']} {row['incomplete'] or ''}, processes {row['processes']}, "
        f"hosts {sorted((h, len(ids)) for h, ids in row['hosts'].items())}, launch "
        f"{row['launch_s']:.2f} s, max lag {row['max_lag']:.2f}, gamma {g} vs sim {gs} "
        f"({(g - gs) / gs * 100 if g and gs else float('nan'):+.1f} %), sends {row['sends']} "
        f"receives {row['receives']}; whole command {wall:.1f} s; controller CPU {ctl_cpu:.1f} "
        f"s = {ctl_cpu / (nodes * run_s) * 1e6:.0f} us per node-second of the "
        f"{run_s:.0f} s run",
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="k10,k50", help="k10,k50,hosts4")
    ap.add_argument("--pairs", type=int, default=2, help="K=1/K=10 pairs in k10")
    ap.add_argument("--period", type=float, default=0.02, help="k10's --period")
    ap.add_argument("--hosts-period", type=float, default=0.2, help="hosts4's --period")
    ap.add_argument("--hosts-nodes", type=int, default=1000, help="hosts4's --nodes")
    ap.add_argument("--hosts-k", type=int, default=50, help="hosts4's --nodes-per-process")
    ap.add_argument("--hosts-iterations", type=int, default=100, help="hosts4's --iterations")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    if "k10" in parts:
        k10(args.pairs, args.period)
    if "k50" in parts:
        k50()
    if "hosts4" in parts:
        hosts4(args.hosts_nodes, args.hosts_k, args.hosts_period, args.hosts_iterations)


if __name__ == "__main__":
    main()
