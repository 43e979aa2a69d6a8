"""Benchmark of the zenoh backend (issue 3's performance figures).

Prints: launch-to-all-alive time and total PSS of a 100-node swarm; message throughput of the
project's transport (codec frame + BLOCK express publisher + queue + MAC check, decode) as a
ratio of raw zenoh-python pub/sub measured in the same process on the same payloads (100 B,
2 KB); 100 nodes at 10 iterations/s for --soak seconds (lost messages = sends − receives in
unicast counting, CPU per node); the wall time of one 80-node b-cast and one 80-node iPkt run.
Run: .venv/bin/python bench/bench_zenoh.py [--soak 60]
"""

from __future__ import annotations

import argparse
import os
import queue
import threading
import time
from pathlib import Path

import zenoh

from tartarus_py.codec import Codec
from tartarus_py.config import RunParams, RunSpec, ZenohSettings
from tartarus_py.emulate import run_seed
from tartarus_py.zsession import client_config, open_session, router_config, router_locators


def _descendants(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        for c in children.get(pid, []):
            out.append(c)
            todo.append(c)
    return out


def _pss_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def swarm_launch_and_pss(launcher, n: int = 100) -> dict:
    peak = {"kb": 0, "procs": 0}
    stop = threading.Event()

    def watch() -> None:
        while not stop.wait(0.2):
            pids = _descendants(os.getpid())
            total = sum(_pss_kb(p) for p in pids) + _pss_kb(os.getpid())
            if len(pids) > peak["procs"] or total > peak["kb"]:
                peak["kb"], peak["procs"] = max(peak["kb"], total), max(peak["procs"], len(pids))

    t = threading.Thread(target=watch, daemon=True)
    t.start()
    spec = RunSpec(
        n, "bcast", 0, 0, 0, run_seed(0, n, 0), RunParams(until="cap", iterations=30), "zenoh"
    )
    row = launcher.run(spec)
    stop.set()
    t.join()
    return {"launch_s": row["launch_s"], "pss_mb": peak["kb"] / 1024, "procs": peak["procs"]}


def throughput(endpoint: str, size: int, count: int) -> tuple[float, float]:
    """Messages per second: raw zenoh pub/sub vs the project's transport, same payload size."""
    z = ZenohSettings()
    codec = Codec(b"k" * 32)
    from ipm.ipkt import Payload
    from tartarus_py.messages import Controller

    # A controller message whose frame is about `size` bytes.
    k = max(1, (size - 60) // 9)
    frame = codec.encode(1, Controller(payload=Payload(weights=[0.5] * k, fitness=3.0)), 0)
    raw_payload = b"x" * len(frame)
    results = []
    with (
        open_session(client_config(z, endpoint), joining=endpoint) as pub_s,
        open_session(client_config(z, endpoint), joining=endpoint) as sub_s,
    ):
        for mode in ("raw", "ours"):
            key = f"bench/{mode}/{size}"
            done = threading.Event()
            got = [0]
            if mode == "raw":

                def cb(sample, got=got, done=done):
                    sample.payload.to_bytes()
                    got[0] += 1
                    if got[0] == count:
                        done.set()

                sub = sub_s.declare_subscriber(key, cb)
            else:
                q: queue.SimpleQueue = queue.SimpleQueue()
                sub = sub_s.declare_subscriber(key, lambda s, q=q: q.put(s.payload.to_bytes()))

                def consume(q=q, got=got, done=done):
                    while got[0] < count:
                        codec.decode(q.get())
                        got[0] += 1
                    done.set()

                threading.Thread(target=consume, daemon=True).start()
            # The project's publisher is set as node processes set theirs (express).
            pub = pub_s.declare_publisher(
                key, congestion_control=zenoh.CongestionControl.BLOCK, express=(mode == "ours")
            )
            time.sleep(0.3)
            t0 = time.perf_counter()
            for _ in range(count):
                if mode == "raw":
                    pub.put(raw_payload)
                else:
                    pub.put(
                        codec.encode(
                            1, Controller(payload=Payload(weights=[0.5] * k, fitness=3.0)), 0
                        )
                    )
            done.wait(60)
            results.append(got[0] / (time.perf_counter() - t0))
            sub.undeclare()
            pub.undeclare()
    return results[0], results[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--soak", type=float, default=60.0, help="seconds of the 100-node soak")
    ap.add_argument(
        "--parts", default="launch,throughput,soak,runs", help="which parts to run, comma-separated"
    )
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    from tartarus_py.backends.zenoh_launch import ZenohLauncher

    with ZenohLauncher(ZenohSettings()) as launcher:
        if "launch" in parts:
            _launch(launcher)
        if "throughput" in parts:
            _throughput()
        if "soak" in parts:
            _soak(launcher, args.soak)
        if "runs" in parts:
            _runs(launcher)


def _launch(launcher) -> None:
    s = swarm_launch_and_pss(launcher)
    print(
        f"100 node processes: launch to all alive {s['launch_s']:.2f} s "
        f"(= {s['launch_s'] / 2:.2f} x the 2 s budget); total PSS {s['pss_mb']:.0f} MB "
        f"over {s['procs']} processes (= {s['pss_mb'] / 1024:.2f} x the 1 GB budget)"
    )


def _throughput() -> None:
    # Alternate raw and project runs and take the median ratio: a single burst of tiny puts
    # finishes in tens of ms, and one disturbance on this machine changes it several-fold.
    with open_session(router_config(ZenohSettings())) as r:
        ep = router_locators(r)[0]
        for size, count in ((100, 60000), (2000, 20000)):
            pairs = [throughput(ep, size, count) for _ in range(3)]
            ratios = sorted(ours / raw for raw, ours in pairs)
            raw = sorted(p[0] for p in pairs)[1]
            ours = sorted(p[1] for p in pairs)[1]
            print(
                f"throughput {size:>4} B: raw zenoh {raw:,.0f} msg/s, project transport "
                f"{ours:,.0f} msg/s (medians of 3); ratio median {ratios[1]:.2f} x raw "
                f"(runs: {', '.join(f'{x:.2f}' for x in ratios)})"
            )


def _soak(launcher, seconds: float) -> None:
    iters = int(seconds * 10)
    spec = RunSpec(
        100,
        "bcast",
        0,
        0,
        0,
        run_seed(0, 100, 0),
        RunParams(until="cap", iterations=iters, period=0.1),
        "zenoh",
    )
    t0 = time.perf_counter()
    row = launcher.run(spec)
    wall = time.perf_counter() - t0
    lost = row["sends"] - row["receives"]
    print(
        f"soak: 100 nodes x {iters} iterations at 10 it/s in {wall:.1f} s: "
        f"{row['sends']} sends, {row['receives']} receives, lost {lost}, "
        f"rejected {row['rejected']}, CPU per node {row['cpu_s_per_node']:.2f} s "
        f"({row['cpu_s_per_node'] / (iters * 0.1) * 100:.1f} % of one core)"
    )


def _runs(launcher) -> None:
    for scheme, x in (("bcast", 0), ("ipkt", 8)):
        spec = RunSpec(80, scheme, x, 0, 0, run_seed(0, 80, 0), RunParams(), "zenoh")
        t0 = time.perf_counter()
        row = launcher.run(spec)
        print(
            f"one 80-node {scheme} run (x={x}, until converged): "
            f"{time.perf_counter() - t0:.1f} s wall (launch {row['launch_s']:.2f} s, "
            f"t90 {row['t90']}, gamma {row['gamma']:.1f}, eta {row['eta']})"
        )


if __name__ == "__main__":
    main()
