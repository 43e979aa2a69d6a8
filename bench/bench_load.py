"""`tartarus_py.load` of a study-sized results folder (issue 24: a 2,020-run study folder
within 2 s), against reading the same rows without pandas in the same process.

    python bench/bench_load.py                  # 2,020 rows made from a real sweep's rows
    python bench/bench_load.py --study DIR      # a study folder of your own

Without --study, a 15-run sweep (N = 20, 5 runs) is made in a temporary folder and its rows
repeated, each with a condition and base seed as a study writes them, into a runs.jsonl.gz of
2,020 lines. Each figure is the median of --repeats loads; pandas' import is timed apart.
"""

from __future__ import annotations

import argparse
import gzip
import json
import statistics
import tempfile
import time
from pathlib import Path

import tartarus_py
from tartarus_py.analysis.frames import load, rows_of


def _study(folder: Path, runs: int) -> Path:
    rows = tartarus_py.sweep(folder / "sweep", nodes=(20,), runs=5, jobs=0)
    with gzip.open(folder / "runs.jsonl.gz", "wt") as fh:
        for i in range(runs):
            row = {"condition": f"c{i // len(rows)}", "base_seed": 4242, **rows[i % len(rows)]}
            fh.write(json.dumps(row, sort_keys=True) + "\n")
    return folder


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, help="a study folder (default: one made here)")
    ap.add_argument("--runs", type=int, default=2020, help="rows of the folder made here")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    t = time.perf_counter()
    import pandas  # noqa: F401 - timed apart: a session imports it once

    imported = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.study or _study(Path(tmp), args.runs)
        reads, loads = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            rows = rows_of(folder)
            reads.append(time.perf_counter() - t)
            t = time.perf_counter()
            df = load(folder)
            loads.append(time.perf_counter() - t)
        read, full = statistics.median(reads), statistics.median(loads)
        print(
            f"{len(rows):,} runs, {df.shape[1]} columns: load {full:.2f} s (median of "
            f"{args.repeats}), = {full / read:.2f}x reading the rows without pandas "
            f"({read:.2f} s); importing pandas {imported:.2f} s once"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
