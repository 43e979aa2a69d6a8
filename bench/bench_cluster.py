"""A sweep on Dask against the same sweep on the worker pool (issue 23's figure: the default
120-run `tartarus emulate` on a Dask LocalCluster within 1.5x the pool's wall time).

    python bench/bench_cluster.py              # the default sweep, pool and dask in turn
    python bench/bench_cluster.py --pairs 3 -- --nodes 20,40 --runs 5

Each pair runs the same `tartarus emulate` command into two fresh folders, once with
`--executor pool` and once with `--executor dask`, one after the other (the order alternates
pair by pair: these machines are noisy), and prints each wall time, their ratio, and whether
the two folders hold the same rows (every field but the measurements of the execution).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from tartarus_py.experiments.rows import comparable


def _sweep(out: Path, executor: str, extra: list[str]) -> float:
    cmd = [sys.executable, "-m", "tartarus_py", "emulate", "--quiet", "--out", str(out)]
    t = time.perf_counter()
    subprocess.run([*cmd, "--executor", executor, *extra], check=True, capture_output=True)
    return time.perf_counter() - t


def _rows(out: Path) -> list[dict]:
    rows = [comparable(json.loads(line)) for line in (out / "runs.jsonl").read_text().splitlines()]
    return sorted(rows, key=lambda r: (r["nodes"], r["scheme"], r["ipkts"], r["run"]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2, help="pool/dask pairs to time")
    ap.add_argument("extra", nargs="*", help="flags for tartarus emulate (after --)")
    args = ap.parse_args()
    ratios = []
    with tempfile.TemporaryDirectory(prefix="bench-cluster-") as tmp:
        for k in range(args.pairs):
            order = ("pool", "dask") if k % 2 == 0 else ("dask", "pool")
            wall = {ex: _sweep(Path(tmp) / f"{ex}-{k}", ex, args.extra) for ex in order}
            same = _rows(Path(tmp) / f"pool-{k}") == _rows(Path(tmp) / f"dask-{k}")
            ratios.append(wall["dask"] / wall["pool"])
            print(
                f"pair {k + 1}: pool {wall['pool']:.1f} s, dask {wall['dask']:.1f} s, "
                f"dask/pool {ratios[-1]:.2f}x, same rows: {same}",
                flush=True,
            )
    print(f"dask/pool wall time: median {statistics.median(ratios):.2f}x over {len(ratios)} pairs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
