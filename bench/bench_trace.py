"""Benchmark of traces and replays (issue 13's performance figures).

Prints, for an 80-node run of each scheme on the sim backend:
- the trace overhead: wall time of the run with --trace (trace written to a file) over the
  same run without, alternated, medians of --reps pairs (the issue's bound: 1.10);
- the trace's size: bytes per node-iteration, and the file's size (the issue's bound: 5 MB);
- the replay time of the iPkt run: GIF, MP4 (where ffmpeg is) and HTML, and, with
  `--baseline`, the same GIF drawn by matplotlib's FuncAnimation redrawing the whole figure
  at each frame (the first design), as a ratio.
With `--zenoh` it also measures tracing on the zenoh backend, where a run's wall time is set by
its period: CPU per node-iteration (`cpu_us_per_iteration`) of a 40-node b-cast run to a cap
of 100 iterations with and without --trace, alternated, medians of --zenoh-reps pairs.
With `--dashboard` it also measures `tartarus watch` against a live 100-node zenoh run: state
updates per second the dashboard's server publishes, and its /state answers per second.
Run: .venv/bin/python bench/bench_trace.py [--reps 12] [--baseline] [--zenoh] [--dashboard]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from tartarus_py.analysis.scenes import render, swarm_scene
from tartarus_py.analysis.tracefile import read_trace
from tartarus_py.config import RunParams
from tartarus_py.core.seeds import run_seed
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one

N = 80


def _spec(scheme: str, ipkts: int, r: int, **params) -> RunSpec:
    return RunSpec(N, scheme, ipkts, r, 0, run_seed(0, N, r), RunParams(**params))


def _timed(spec: RunSpec, tmp: Path | None) -> tuple[float, dict]:
    t = time.perf_counter()
    row = run_one(spec, traces=tmp)
    return time.perf_counter() - t, row


def overhead(reps: int, tmp: Path) -> dict[str, Path]:
    traces = {}
    cases = (
        ("bcast", 0, {}),
        ("ipkt", 8, {}),
        ("bcast", 0, {"until": "cap", "iterations": 300}),
        ("ipkt", 8, {"until": "cap", "iterations": 300}),
    )
    for scheme, ipkts, params in cases:
        plain, traced = [], []
        for r in range(reps):
            spec = _spec(scheme, ipkts, r % 3, **params)
            # the two alternate which goes first: a slow moment of the machine hits both
            if r % 2:
                (tb, b), (ta, a) = _timed(spec, tmp), _timed(spec, None)
            else:
                (ta, a), (tb, b) = _timed(spec, None), _timed(spec, tmp)
            plain.append(ta)
            traced.append(tb)
            assert a["gamma"] == b["gamma"] and a["curve"] == b["curve"]
            path = tmp / b["trace"].split("/", 1)[1]
            if r == 0:
                traces.setdefault(scheme, path)
                size = path.stat().st_size
                # every node iterates about once per unit of time until the run ends
                per = size / (b["end_time"] * N)
                events = sum(len(v) for v in read_trace(path).cols.values())
        ratio = statistics.median(traced) / statistics.median(plain)
        until = "to the cap of 300" if params else "until converged"
        print(
            f"{scheme:5s} N={N} {until}: run {statistics.median(plain):.3f} s, with --trace "
            f"{statistics.median(traced):.3f} s: overhead ratio {ratio:.3f} (bound 1.10); "
            f"trace {size / 1e3:.1f} kB = {per:.1f} bytes per node-iteration "
            f"({events} column values; bound 5 MB)"
        )
    return traces


def replay_times(trace_path: Path, tmp: Path, baseline: bool) -> None:
    import shutil

    trace = read_trace(trace_path)
    kinds = [".gif", ".html"] + ([".mp4"] if shutil.which("ffmpeg") else [])
    times = {}
    for suffix in kinds:
        t = time.perf_counter()
        render(trace, tmp / f"r{suffix}", frames=200)
        times[suffix] = time.perf_counter() - t
    line = ", ".join(f"{k[1:].upper()} {v:.2f} s" for k, v in times.items())
    print(f"replay of the N={N} iPkt run, 200 frames: {line}")
    if baseline:
        t = time.perf_counter()
        _full_redraw_gif(swarm_scene(trace, 200), tmp / "base.gif")
        base = time.perf_counter() - t
        print(
            f"  the first design (FuncAnimation, whole figure redrawn per frame): GIF "
            f"{base:.2f} s; this design / it = {times['.gif'] / base:.3f}"
        )


def _full_redraw_gif(scene: dict, out: Path) -> None:
    """The first design, kept here only to be measured against."""
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from tartarus_py.analysis import animate as a

    with a.style():
        fig, update, _ = a._swarm(scene)
        FigureCanvasAgg(fig)
        anim = animation.FuncAnimation(fig, update, frames=len(scene["frames"]), blit=False)
        anim.save(str(out), writer=animation.PillowWriter(fps=12), dpi=80)


def zenoh_cost(reps: int, tmp: Path) -> None:
    import json
    import subprocess
    import sys

    def cpu(traced: bool, k: int) -> float:
        out = tmp / f"z{k}{'t' if traced else ''}"
        args = ["--nodes", "40", "--runs", "1", "--schemes", "bcast", "--until", "cap",
                "--iterations", "100", "--seed", str(k)]  # fmt: skip
        args += ["--trace"] if traced else []
        subprocess.run(
            [sys.executable, "-m", "tartarus_py", "emulate", "--backend", "zenoh", "--quiet",
             "--out", str(out), *args],
            check=True, stdout=subprocess.DEVNULL, timeout=300,
        )  # fmt: skip
        return json.loads((out / "runs.jsonl").read_text())["cpu_us_per_iteration"]

    plain, traced = [], []
    for k in range(reps):
        order = (False, True) if k % 2 == 0 else (True, False)
        got = {t: cpu(t, k) for t in order}
        plain.append(got[False])
        traced.append(got[True])
    a, b = statistics.median(plain), statistics.median(traced)
    print(
        f"zenoh N=40 b-cast, 100 iterations at the default period: CPU per node-iteration "
        f"{a:.0f} us, with --trace {b:.0f} us: ratio {b / a:.3f} ({reps} pairs)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=12)
    ap.add_argument("--baseline", action="store_true")
    ap.add_argument("--dashboard", action="store_true")
    ap.add_argument("--zenoh", action="store_true")
    ap.add_argument("--zenoh-reps", type=int, default=4)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        traces = overhead(args.reps, tmp)
        replay_times(traces["ipkt"], tmp, args.baseline)
        if args.zenoh:
            zenoh_cost(args.zenoh_reps, tmp)
    if args.dashboard:
        from bench_watch import dashboard  # a zenoh run of 100 processes: only when asked

        dashboard()


if __name__ == "__main__":
    main()
