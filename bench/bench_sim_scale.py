"""One embedded-backend run at a large N, timed (issue 23's figures: N = 10^4 within 10 s a
run, N = 10^5 within 3 minutes, RSS within 4 GB).

    python bench/bench_sim_scale.py                       # N = 10,000, b-cast and iPkt 5 %
    python bench/bench_sim_scale.py --nodes 100000 --schemes bcast

Each run is `run_one` of the sweep's run 0 at that size (the paper's defaults), in this
process; a run at N = 1,000 is timed first in the same process as the baseline, and each
large run is printed with its wall time, its time per node-iteration as a ratio to the
baseline's (1.0: cost grows with N x iterations and no faster), and the process's peak RSS.
"""

from __future__ import annotations

import argparse
import resource
import time

from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one


def _run(n: int, scheme: str) -> tuple[float, float, dict]:
    ipkts = max(1, n * 5 // 100) if scheme == "ipkt" else 0
    spec = RunSpec.make(n, scheme, ipkts)
    t = time.perf_counter()
    row = run_one(spec)
    wall = time.perf_counter() - t
    return wall, wall / (n * max(row["end_time"], 1.0)), row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=10_000)
    ap.add_argument("--schemes", default="bcast,ipkt")
    args = ap.parse_args()
    for scheme in args.schemes.split(","):
        _, base, _ = _run(1000, scheme)
        wall, per, row = _run(args.nodes, scheme)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(
            f"N={args.nodes} {scheme}: {wall:.1f} s (end {row['end_time']:.1f} iterations, "
            f"gamma {row['gamma']:.1f}); per node-iteration {per * 1e6:.1f} us = "
            f"{per / base:.2f}x N=1000's; peak RSS {rss:.0f} MB",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
