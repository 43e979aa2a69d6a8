"""How long `tartarus study` takes, and where the time goes (issue 10's figures: the full
`--preset paper` within 45 minutes on the 2-core reference machine, `--runs 4` within 3).

    python bench/bench_study.py --runs 4            # a fresh quick study, timed
    python bench/bench_study.py --out DIR           # the breakdown of a study already made

It runs `tartarus study --preset paper` into a fresh folder (unless --out names one that
exists) and prints the command's wall time, the runs' own wall time summed per kind of
condition, and the ratio of the command's wall time to the runs' (summed, divided by the
workers): 1.0 would be no overhead at all; the rest is start-up, scheduling and the report.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def _kind(folder: str) -> str:
    name = folder.split("@")[0]
    if "[" in name or "." in name and "=" in name:
        return "sensitivity"
    if name.startswith(("emu-", "cap-")):
        return "emulator"
    if "-k" in name:
        return "sharing between robots"
    return "claims 3-4 (learning)"


def breakdown(out: Path) -> dict[str, tuple[int, float]]:
    """{kind of condition: (runs, summed wall seconds of its runs)}."""
    parts: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])
    for runs in out.glob("runs/*/runs.jsonl"):
        for line in runs.read_text().splitlines():
            row = json.loads(line)
            p = parts[_kind(runs.parent.name)]
            p[0] += 1
            p[1] += row.get("wall_s", 0.0)
    return {k: (int(v[0]), v[1]) for k, v in sorted(parts.items())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=0, help="--runs of the study (0: the protocol's)")
    ap.add_argument("--jobs", type=int, default=0, help="--jobs of the study (0: one per core)")
    ap.add_argument("--out", default="", help="a study folder to read (or to make)")
    args = ap.parse_args()
    jobs = args.jobs or os.cpu_count() or 1
    tmp = None
    if args.out:
        out = Path(args.out)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="bench-study-")
        out = Path(tmp.name) / "study"
    wall = None
    if not (out / "claims.csv").exists():
        cmd = [sys.executable, "-m", "tartarus_py", "study", "--preset", "paper", "--quiet"]
        cmd += ["--out", str(out), "--jobs", str(jobs)]
        if args.runs:
            cmd += ["--runs", str(args.runs)]
        t0 = time.monotonic()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.monotonic() - t0
    parts = breakdown(out)
    total_runs = sum(n for n, _ in parts.values())
    total_s = sum(s for _, s in parts.values())
    print(f"study {out}: {total_runs} runs, {jobs} workers")
    for kind, (n, s) in parts.items():
        print(f"  {kind:<26} {n:5d} runs  {s:8.1f} s of runs  ({100 * s / total_s:4.1f} %)")
    if wall is not None:
        ideal = total_s / jobs
        print(f"wall time of the command: {wall:.1f} s ({wall / 60:.1f} min)")
        print(f"runs' own time / workers: {ideal:.1f} s; command / that = {wall / ideal:.2f}")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
