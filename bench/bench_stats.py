"""Benchmark of a study's statistics (issue 20, point 5): the 95 % percentile bootstrap CI of
a paired mean difference, the hand-written loop of before against scipy.stats.bootstrap
vectorised (analysis/inference.py), in this process on the same data, as a ratio; and the
cost of a whole paired claim (test, other direction, bootstrap CI, Hodges–Lehmann interval by
inverting the test); and a trend's CI (Kendall's τ over every resample): one scipy call per
resample against analysis/inference.py's blocks of sign matrices, bit-identical by test.

Run: .venv/bin/python bench/bench_stats.py [--runs 60] [--boot 2000] [--reps 20]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy import stats

from tartarus_py.analysis import inference


def loop_ci(d: np.ndarray, boot: int, seed: int) -> tuple[float, float]:
    """The bootstrap as it was: one resample and one mean per Python iteration."""
    rng = np.random.default_rng(seed)
    draws = np.array([float(np.mean(rng.choice(d, len(d)))) for _ in range(boot)])
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(lo), float(hi)


def scipy_tau(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """τ of each resample as it was: one scipy.stats.kendalltau call per resample."""
    x2, y2 = np.atleast_2d(x), np.atleast_2d(y)
    return np.array([stats.kendalltau(u, v).statistic for u, v in zip(x2, y2, strict=True)])


def trend_ratio(runs: int, boot: int, reps: int) -> None:
    """A trend claim's CI (three levels of a factor, `runs` runs each), old/new per pair."""
    rng = np.random.default_rng(1)
    x = np.repeat([5.0, 10.0, 20.0], runs)
    y = np.round(30 - x + rng.normal(0, 3, len(x)), 2)
    ratios, new_t = [], []
    for k in range(reps):
        t = time.perf_counter()
        old = inference._ci((x, y), scipy_tau, boot, k, paired=True)
        mid = time.perf_counter()
        new = inference._ci((x, y), inference._tau, boot, k, paired=True)
        end = time.perf_counter()
        assert old == new, (old, new)
        ratios.append((mid - t) / (end - mid))
        new_t.append(end - mid)
    print(
        f"trend CI, 3 levels x {runs} runs x {boot} resamples: sign blocks "
        f"{statistics.median(new_t) * 1e3:.0f} ms; per-resample scipy/blocks median "
        f"{statistics.median(ratios):.1f}x (min {min(ratios):.1f}, max {max(ratios):.1f}, "
        f"{reps} pairs, intervals equal)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=60, help="paired runs")
    ap.add_argument("--boot", type=int, default=2000, help="resamples")
    ap.add_argument("--reps", type=int, default=20, help="alternating pairs timed")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    d = rng.normal(0.3, 1.0, args.runs)
    ratios, old_t, new_t = [], [], []
    for k in range(args.reps):
        t = time.perf_counter()
        loop_ci(d, args.boot, k)
        old = time.perf_counter() - t
        t = time.perf_counter()
        inference._ci((d,), inference._mean, args.boot, k)
        new = time.perf_counter() - t
        ratios.append(old / new)
        old_t.append(old)
        new_t.append(new)
    print(
        f"bootstrap CI, {args.runs} pairs x {args.boot} resamples: loop "
        f"{statistics.median(old_t) * 1e3:.1f} ms, scipy vectorised "
        f"{statistics.median(new_t) * 1e3:.2f} ms; loop/scipy median "
        f"{statistics.median(ratios):.1f}x (min {min(ratios):.1f}, max {max(ratios):.1f}, "
        f"{args.reps} pairs)"
    )
    b = rng.normal(0.0, 1.0, args.runs)
    t = time.perf_counter()
    for _ in range(args.reps):
        inference.paired(d + b, b, "greater", args.boot)
    whole = (time.perf_counter() - t) / args.reps
    print(
        f"a whole paired claim (both directions, CI, Hodges-Lehmann interval): {whole * 1e3:.0f} ms"
    )
    trend_ratio(args.runs // 3, args.boot, max(3, args.reps // 4))


if __name__ == "__main__":
    main()
