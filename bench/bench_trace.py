"""Benchmark of traces and replays (issue 13's performance figures).

Prints, for an 80-node run of each scheme on the sim backend:
- the trace overhead: the run's time with --trace (trace written to a file) over the same
  run's without, back to back, alternating which goes first: the median of --reps pairs'
  ratios (the issue's bound: 1.10). The run is one CPU-bound process, so its time is its CPU
  time (process_time), which other processes of the machine do not inflate;
- the trace's size: bytes per node-iteration, and the file's size (the issue's bound: 5 MB);
- the replay time of the iPkt run: GIF, MP4 (where ffmpeg is) and HTML, and, with
  `--baseline`, the same GIF drawn by matplotlib's FuncAnimation redrawing the whole figure
  at each frame (the first design), as a ratio.
With `--valgrind` the overhead is also counted in instructions (valgrind's callgrind, which
counts the same for the same run whatever the machine is doing): the program with the run,
with the traced run, and with neither, each after a small warm-up of both kinds (imports
done), so (traced - neither) / (plain - neither) is the run's own ratio.
With `--zenoh` it also measures tracing on the zenoh backend, where a run's wall time is set by
its period: CPU per node-iteration (`cpu_us_per_iteration`) of a 40-node b-cast run to a cap
of 100 iterations with and without --trace, alternated, medians of --zenoh-reps pairs.
With `--dashboard` it also measures `tartarus watch` against a live 100-node zenoh run: state
updates per second the dashboard's server publishes, and its /state answers per second.
Run: .venv/bin/python bench/bench_trace.py [--reps 16] [--baseline] [--valgrind] [--zenoh]
     [--dashboard]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from tartarus_py.analysis.scenes import render, swarm_scene
from tartarus_py.config import RunParams
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.results.tracefile import read_trace

N = 80


def _spec(scheme: str, ipkts: int, r: int, **params) -> RunSpec:
    return RunSpec.make(N, scheme, ipkts, run=r, params=RunParams(**params))


def _timed(spec: RunSpec, tmp: Path | None) -> tuple[float, dict]:
    t = time.process_time()  # the run is one CPU-bound process: its CPU time is its wall time
    row = run_one(spec, traces=tmp)
    return time.process_time() - t, row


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
        # Each pair ran back to back: the median of the pairs' ratios is the steadiest figure
        # on a noisy machine (a slow spell hits both of a pair); the fastest of each beside it.
        ratio = statistics.median(b / a for a, b in zip(plain, traced, strict=True))
        fastest = min(traced) / min(plain)
        until = "to the cap of 300" if params else "until converged"
        print(
            f"{scheme:5s} N={N} {until}: run {statistics.median(plain):.3f} s CPU, with --trace "
            f"{statistics.median(traced):.3f} s: overhead ratio {ratio:.3f} (median of {reps} "
            f"pairs; bound 1.10; fastest/fastest {fastest:.3f}); "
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


def _one(mode: str, scheme: str, ipkts: int, until: str, tmp: Path) -> None:
    """One program for valgrind: warm-ups of both kinds, then the run asked for (or none)."""
    params = {"until": until, "iterations": 300} if until == "cap" else {}
    warm = RunSpec.make(6, scheme, min(ipkts, 1), params=RunParams(**params))
    run_one(warm)
    run_one(warm, traces=tmp / "warm")
    if mode != "none":
        run_one(_spec(scheme, ipkts, 0, **params), traces=tmp if mode == "traced" else None)


def instructions(tmp: Path) -> None:
    import subprocess
    import sys

    for scheme, ipkts, until in (("bcast", 0, "converged"), ("ipkt", 8, "converged"),
                                 ("bcast", 0, "cap")):  # fmt: skip
        counts = {}
        for mode in ("none", "plain", "traced"):
            out = tmp / f"cg.{mode}"
            subprocess.run(
                ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
                 __file__, "--one", mode, scheme, str(ipkts), until, str(tmp)],
                check=True, capture_output=True, timeout=1800,
            )  # fmt: skip
            head = out.read_text(errors="replace").split("summary:", 1)[1].split()[0]
            counts[mode] = int(head)
        run = counts["plain"] - counts["none"]
        traced = counts["traced"] - counts["none"]
        what = "to the cap of 300" if until == "cap" else "until converged"
        print(
            f"{scheme:5s} N={N} {what}, instructions (callgrind): run {run / 1e6:.0f} M, with "
            f"--trace {traced / 1e6:.0f} M: overhead ratio {traced / run:.3f} (bound 1.10)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=12)
    ap.add_argument("--baseline", action="store_true")
    ap.add_argument("--dashboard", action="store_true")
    ap.add_argument("--zenoh", action="store_true")
    ap.add_argument("--valgrind", action="store_true")
    ap.add_argument("--one", nargs=5, help=argparse.SUPPRESS)
    ap.add_argument("--zenoh-reps", type=int, default=4)
    args = ap.parse_args()
    if args.one:
        mode, scheme, ipkts, until, tmp = args.one
        _one(mode, scheme, int(ipkts), until, Path(tmp))
        return
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        traces = overhead(args.reps, tmp)
        replay_times(traces["ipkt"], tmp, args.baseline)
        if args.valgrind:
            instructions(tmp)
        if args.zenoh:
            zenoh_cost(args.zenoh_reps, tmp)
    if args.dashboard:
        from bench_watch import dashboard  # a zenoh run of 100 processes: only when asked

        dashboard()


if __name__ == "__main__":
    main()
