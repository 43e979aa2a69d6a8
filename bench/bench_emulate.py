"""Benchmark of the sharing emulator (issues 2 and 9's performance figures).

Prints: the default sweep's wall time through the real CLI (jobs 1 and 2, as a ratio of the
60 s budget and of each other); one N = 1000 run per scheme (vs the 30 s budget); the cost
per node-iteration at growing N, as a ratio to the bare OR-gate evaluation measured in this
same process (the learner's own work, so the ratio is the emulator's overhead); and where the
time of an N = 1000 run goes, by module.

With `--baseline REV` it first measures this tree against the commit REV in the same run,
through the same command line (a git worktree of REV, run from its own folder): the default
sweep's wall time and the cost per node-iteration, alternating the two trees and taking
medians, as ratios this tree / REV (below 1: faster).
Run: .venv/bin/python bench/bench_emulate.py [--baseline c83be9a] [--skip-sweep]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

from tartarus_py.config import RunParams
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.scenarios.orgate import N_WEIGHTS, OrGate

ROOT = Path(__file__).resolve().parents[1]


def bare_evaluation_us(k: int = 20000) -> float:
    task = OrGate()
    w = np.random.default_rng(0).uniform(-1, 1, (k, N_WEIGHTS))
    t = time.perf_counter()
    for row in w:
        task.evaluate(row)
    return (time.perf_counter() - t) / k * 1e6


def cli(tree: Path, *args: str) -> tuple[float, list[dict]]:
    """`python -m tartarus_py emulate ARGS` of `tree` (ROOT, this checkout; or a folder a
    baseline was installed into, imported first through PYTHONPATH): (wall seconds of the
    command, its rows)."""
    env = None if tree == ROOT else {**os.environ, "PYTHONPATH": str(tree)}
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "o"
        t = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "tartarus_py", "emulate", "--quiet", "--out", str(out), *args],
            check=True,
            stdout=subprocess.DEVNULL,
            cwd=tree,
            env=env,
        )
        wall = time.perf_counter() - t
        return wall, [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


def cli_sweep(jobs: int, tree: Path = ROOT) -> float:
    return cli(tree, "--jobs", str(jobs))[0]


def per_iteration_us(tree: Path, n: int, scheme: str) -> float:
    """Microseconds per node-iteration of one run to the cap (the run's own wall_s)."""
    x = ["--ipkts", str(max(1, n // 10))] if scheme == "ipkt" else []
    _, (row,) = cli(
        tree, "--nodes", str(n), "--runs", "1", "--schemes", scheme, *x,
        "--until", "cap", "--iterations", "50", "--jobs", "1",
    )  # fmt: skip
    return row["wall_s"] / row["evaluations"] * 1e6


def against_baseline(rev: str, repeat: int, sweep: bool) -> None:
    """This tree vs commit `rev`, alternating, medians of `repeat` (module docstring)."""
    with tempfile.TemporaryDirectory() as d:
        base = Path(d) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(base), rev],
            check=True,
            cwd=ROOT,
            capture_output=True,
        )
        # Installed, not run from its checkout: the package's folders (analysis, agents, ...)
        # map into tartarus_py only once installed, and this checkout's editable install
        # would otherwise lend the baseline its own.
        site = Path(d) / "site"
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
             "--no-build-isolation", "--target", str(site), str(base)],
            check=True,
        )  # fmt: skip
        try:
            trees = {"this tree": ROOT, rev: site}
            print(f"this tree against {rev} (medians of {repeat}, alternating):")
            if sweep:
                walls: dict[str, list[float]] = {k: [] for k in trees}
                for _ in range(repeat):
                    for k, tree in trees.items():
                        walls[k].append(cli_sweep(2, tree))
                now, then = (statistics.median(walls[k]) for k in trees)
                print(
                    f"  default sweep (120 runs, jobs=2): {now:.1f} s vs {then:.1f} s "
                    f"= {now / then:.2f} x"
                )
            for n in (20, 80, 320, 1000):
                for scheme in ("bcast", "ipkt"):
                    us: dict[str, list[float]] = {k: [] for k in trees}
                    for _ in range(repeat):
                        for k, tree in trees.items():
                            us[k].append(per_iteration_us(tree, n, scheme))
                    now, then = (statistics.median(us[k]) for k in trees)
                    print(
                        f"  per node-iteration N={n:<5} {scheme:5} {now:5.1f} us vs "
                        f"{then:5.1f} us = {now / then:.2f} x"
                    )
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True
            )


def one_run(n: int, scheme: str, x: int, **params) -> tuple[float, dict]:
    spec = RunSpec.make(n, scheme, x, params=RunParams(**params))
    t = time.perf_counter()
    row = run_one(spec)
    return time.perf_counter() - t, row


def profile_by_module(n: int) -> list[tuple[str, float]]:
    spec = RunSpec.make(n, "bcast")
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
    ap.add_argument("--baseline", default="", help="also compare with this commit, in this run")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per tree (medians)")
    args = ap.parse_args()
    if args.baseline:
        against_baseline(args.baseline, args.repeat, not args.skip_sweep)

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
