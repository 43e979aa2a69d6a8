"""Benchmark of packed node processes (issue 23, point 2 and 4's figures): K nodes per OS
process (`--nodes-per-process K`) against one per node, in the same command, each against the
same run on the sim backend.

Parts (`--parts`, comma-separated):
- `k10`: 100 nodes b-cast at --period 0.02 (`--period`), K = 10 against K = 1 (alternating, `--pairs`):
  CPU per node-iteration, launch to all alive, peak PSS, max lag, complete, gamma against sim;
- `k50`: 1,000 nodes b-cast at --period 0.1 with K = 50: complete, gamma against sim, launch
  to all alive, peak PSS of every process of the run (the launcher's included).
Run: .venv/bin/python bench/bench_packing.py [--parts k10,k50] [--pairs 2] [--period 0.02]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import threading

from bench_zenoh import _descendants, _pss_kb

from tartarus_py.config import RunParams, ZenohSettings
from tartarus_py.core.seeds import run_seed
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
    spec = RunSpec(n, "bcast", 0, seed, 0, run_seed(0, n, seed), p)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="k10,k50", help="k10,k50")
    ap.add_argument("--pairs", type=int, default=2, help="K=1/K=10 pairs in k10")
    ap.add_argument("--period", type=float, default=0.02, help="k10's --period")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    if "k10" in parts:
        k10(args.pairs, args.period)
    if "k50" in parts:
        k50()


if __name__ == "__main__":
    main()
