"""Benchmark of the sharing emulator (issue 2's performance figures).

Prints: the default sweep's wall time through the real CLI (jobs 1 and 2, as a ratio of the
60 s budget and of each other); one N = 1000 run per scheme (vs the 30 s budget); the cost
per node-iteration at growing N, as a ratio to the bare OR-gate evaluation measured in this
same process (the learner's own work, so the ratio is the emulator's overhead); and where the
time of an N = 1000 run goes, by module. Run: .venv/bin/python bench/bench_emulate.py
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from tartarus_py.config import RunParams
from tartarus_py.emulate import RunSpec, run_one, run_seed
from tartarus_py.scenarios.orgate import N_WEIGHTS, OrGate


def bare_evaluation_us(k: int = 20000) -> float:
    task = OrGate()
    w = np.random.default_rng(0).uniform(-1, 1, (k, N_WEIGHTS))
    t = time.perf_counter()
    for row in w:
        task.evaluate(row)
    return (time.perf_counter() - t) / k * 1e6


def cli_sweep(jobs: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "tartarus_py",
                "emulate",
                "--quiet",
                "--jobs",
                str(jobs),
                "--out",
                str(Path(d) / "o"),
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return time.perf_counter() - t


def one_run(n: int, scheme: str, x: int, **params) -> tuple[float, dict]:
    spec = RunSpec(n, scheme, x, 0, 0, run_seed(0, n, 0), RunParams(**params))
    t = time.perf_counter()
    row = run_one(spec)
    return time.perf_counter() - t, row


def profile_by_module(n: int) -> list[tuple[str, float]]:
    spec = RunSpec(n, "bcast", 0, 0, 0, run_seed(0, n, 0), RunParams())
    prof = cProfile.Profile()
    prof.runcall(run_one, spec)
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values())
    by: dict[str, float] = defaultdict(float)
    for (file, _, func), v in st.stats.items():
        if "site-packages/simpy" in file:
            key = "simpy (event loop)"
        elif "/site-packages/" in file or file == "~":
            key = (
                f"libraries / builtins ({func.split(' ')[-1][:30]})"
                if file == "~"
                else "other libraries"
            )
            key = "builtins (hmac, numpy calls, msgpack)" if file == "~" else key
        else:
            key = "/".join(Path(file).parts[-2:])
        by[key] += v[2]  # tottime
    return sorted(((k, t / total) for k, t in by.items()), key=lambda kv: -kv[1])[:10]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-sweep", action="store_true", help="skip the CLI sweeps")
    args = ap.parse_args()

    base = bare_evaluation_us()
    print(f"baseline: one bare OR-gate evaluation = {base:.1f} us (this process)")

    if not args.skip_sweep:
        w2 = cli_sweep(2)
        w1 = cli_sweep(1)
        print(
            f"default sweep (120 runs) via CLI: jobs=2 {w2:.1f} s = {w2 / 60:.2f} x the 60 s "
            f"budget; jobs=1 {w1:.1f} s; speed-up {w1 / w2:.2f}x"
        )

    for scheme, x in (("bcast", 0), ("ipkt", 200)):
        wall, row = one_run(1000, scheme, x)
        print(
            f"N=1000 {scheme:5} x={x:<3} until converged: {wall:.2f} s = {wall / 30:.3f} x "
            f"the 30 s budget (t90 {row['t90']:.1f}, {row['evaluations']} node-iterations, "
            f"{row['sends']} sends)"
        )

    print("cost per node-iteration (until cap, 50 iterations):")
    for n in (20, 80, 320, 1000):
        for scheme, x in (("bcast", 0), ("ipkt", max(1, n // 10))):
            wall, row = one_run(n, scheme, x, until="cap", iterations=50)
            us = wall / row["evaluations"] * 1e6
            print(
                f"  N={n:<5} {scheme:5} {us:6.1f} us = {us / base:4.1f} x a bare evaluation "
                f"({row['sends'] / row['evaluations']:.2f} sends per node-iteration)"
            )

    print("where the time of an N=1000 b-cast run goes (self time):")
    for key, share in profile_by_module(1000):
        print(f"  {share * 100:5.1f} %  {key}")


if __name__ == "__main__":
    main()
