"""Benchmark of `tartarus watch` beside a live 100-node zenoh run (issue 13's figure).

Starts a router on a free loopback port, a 100-node iPkt emulation through it and the
dashboard, all through the real command line; then for --seconds it asks the dashboard's
/state as fast as one client can. Prints the snapshots per second the dashboard took in
(the controller sends WATCH_S = 0.25 s apart: 4 a second is the ceiling, so the ratio to it is
the figure), the /state answers per second and their median time, and the page's own rate
(it asks every 250 ms).
Run: .venv/bin/python bench/bench_watch.py [--nodes 100] [--seconds 15]
"""

from __future__ import annotations

import argparse
import json
import signal
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from tartarus_py.backends.zenoh.watch import WATCH_S


def _cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "tartarus_py", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _end(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate(timeout=10)


def _state(url: str) -> dict:
    with urllib.request.urlopen(url + "state", timeout=5) as r:
        return json.load(r)


def dashboard(nodes: int = 100, seconds: float = 15.0) -> None:
    with tempfile.TemporaryDirectory() as d:  # outlives every process below
        procs = [_cli("router", "--listen", "tcp/127.0.0.1:0")]
        try:
            loc = procs[0].stdout.readline().split()[-1]
            out = str(Path(d) / "o")
            procs.append(_cli("emulate", "--backend", "zenoh", "--quiet", "--out", out,
                              "--connect", loc, "--nodes", str(nodes), "--runs", "1",
                              "--schemes", "ipkt", "--ipkts", "10", "--until", "cap",
                              "--iterations", "100000"))  # fmt: skip
            procs.append(_cli("watch", "--connect", loc, "--http-port", "0"))
            url = procs[-1].stdout.readline().split()[2]
            deadline = time.monotonic() + 120
            while _state(url).get("phase") != "running":
                if time.monotonic() > deadline:
                    raise SystemExit("the run did not start within 120 s")
                time.sleep(0.2)
            time.sleep(2.0)
            first = _state(url)
            t0 = time.monotonic()
            times = []
            while time.monotonic() - t0 < seconds:
                a = time.perf_counter()
                st = _state(url)
                times.append(time.perf_counter() - a)
            span = time.monotonic() - t0
            rate = (st["updates"] - first["updates"]) / span
            print(
                f"dashboard beside a {nodes}-node zenoh run: {rate:.2f} snapshots/s taken in "
                f"(ceiling {1 / WATCH_S:.0f}/s: ratio {rate * WATCH_S:.3f}); /state answered "
                f"{len(times) / span:.0f} times/s, median {statistics.median(times) * 1e3:.1f} ms "
                f"({len(json.dumps(st)) / 1e3:.1f} kB; the page asks 4 times/s); "
                f"iPkts shown {len(st['scene']['ipkts'])}, solved {st['solved']}/{nodes}"
            )
        finally:
            for p in reversed(procs):
                _end(p)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--seconds", type=float, default=15.0)
    args = ap.parse_args()
    dashboard(args.nodes, args.seconds)


if __name__ == "__main__":
    main()
