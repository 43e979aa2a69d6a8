"""Benchmark of the zenoh backend (issues 3 and 9's performance figures).

Prints: launch-to-all-alive time and total PSS of a 100-node swarm; message throughput of the
project's transport as a node runs it (codec frame + BLOCK publisher + direct callback + queue
+ MAC check and decode on the node's thread) as a ratio of raw zenoh-python pub/sub measured in
the same process on the same frame sizes (100 B, 2 KB), with its default callback and a direct
one; 100 nodes at 10 iterations/s for --soak seconds (lost messages = sends − receives in
unicast counting, CPU per node); the wall time of one 80-node b-cast and one 80-node iPkt run;
and learning robots (`--parts robots`): 100 robot processes with simulated bodies, launch to
all alive, CPU per robot-iteration against the sim backend's in this process, and the wall
time of a 100-robot S1 run on zenoh and on sim.
Run: .venv/bin/python bench/bench_zenoh.py [--soak 60] [--parts launch,throughput,soak,runs,robots]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import queue
import threading
import time
from pathlib import Path

import zenoh

from tartarus_py.backends.sim import SimBackend
from tartarus_py.backends.zenoh.session import (
    client_config,
    direct,
    open_session,
    router_config,
    router_locators,
)
from tartarus_py.config import RunParams, ZenohSettings, learn_from_mapping
from tartarus_py.core.seeds import run_seed
from tartarus_py.experiments import resolve
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.robots.experiment import LearningRobots
from tartarus_py.experiments.robots.runs import Bodies, learn_row, plan_learn
from tartarus_py.experiments.sweep import PRELOAD
from tartarus_py.ipm.ipkt import Payload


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
    spec = RunSpec(n, "bcast", 0, 0, 0, run_seed(0, n, 0), RunParams(until="cap", iterations=30))
    row = run_one(spec, runner=launcher.run)
    stop.set()
    t.join()
    return {"launch_s": row["launch_s"], "pss_mb": peak["kb"] / 1024, "procs": peak["procs"]}


def throughput(endpoint: str, size: int, count: int) -> dict[str, float]:
    """Messages per second on one key, same frame size: raw zenoh-python pub/sub (its default
    callback, and a direct one) against the project's transport as a node runs it."""
    z = ZenohSettings()
    codec = OrGateSharing.wire.codec(b"k" * 32)

    # A controller message whose frame is about `size` bytes; the application builds it once,
    # the transport encodes, MACs, sends, receives, checks and decodes it every time.
    k = max(1, (size - 60) // 9)
    msg = Controller(payload=Payload(weights=[0.5] * k, fitness=3.0))
    raw_payload = b"x" * len(codec.encode(1, msg, 0))
    results = {}
    with (
        open_session(client_config(z, endpoint), joining=endpoint) as pub_s,
        open_session(client_config(z, endpoint), joining=endpoint) as sub_s,
    ):
        for mode in ("raw", "raw-direct", "ours"):
            key = f"bench/{mode}/{size}"
            done = threading.Event()
            got = [0]
            if mode != "ours":

                def cb(sample, got=got, done=done):
                    sample.payload.to_bytes()
                    got[0] += 1
                    if got[0] == count:
                        done.set()

                sub = sub_s.declare_subscriber(key, cb if mode == "raw" else direct(cb))
            else:
                # As NodeDriver does: a direct callback queues the bytes, the node's one
                # thread checks and decodes them.
                q: queue.SimpleQueue = queue.SimpleQueue()
                sub = sub_s.declare_subscriber(
                    key, direct(lambda s, q=q: q.put(s.payload.to_bytes()))
                )

                def consume(q=q, got=got, done=done):
                    while got[0] < count:
                        codec.decode(q.get())
                        got[0] += 1
                    done.set()

                threading.Thread(target=consume, daemon=True).start()
            # Publishers as node processes set theirs: BLOCK, zenoh's batching on.
            pub = pub_s.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
            time.sleep(0.3)
            t0 = time.perf_counter()
            if mode == "ours":
                for _ in range(count):
                    pub.put(codec.encode(1, msg, 0))
            else:
                for _ in range(count):
                    pub.put(raw_payload)
            done.wait(60)
            results[mode] = got[0] / (time.perf_counter() - t0)
            sub.undeclare()
            pub.undeclare()
    return results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--soak", type=float, default=60.0, help="seconds of the 100-node soak")
    ap.add_argument(
        "--parts", default="launch,throughput,soak,runs", help="which parts to run, comma-separated"
    )
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    # Imported here, not at the top: every node process imports this script again (it is the
    # parent's __main__), and what it imports at the top each of them imports too.
    from tartarus_py.backends.zenoh.launcher import ZenohLauncher

    # As `tartarus emulate` opens it: a private router holding 100 node accounts, its ACL on.
    with ZenohLauncher(ZenohSettings(), resolve=resolve, preload=PRELOAD, nodes=100) as launcher:
        if "launch" in parts:
            _launch(launcher)
        if "throughput" in parts:
            _throughput()
        if "soak" in parts:
            _soak(launcher, args.soak)
        if "runs" in parts:
            _runs(launcher)
        if "robots" in parts:
            _robots(launcher)


def _launch(launcher) -> None:
    s = swarm_launch_and_pss(launcher)
    print(
        f"100 node processes: launch to all alive {s['launch_s']:.2f} s "
        f"(= {s['launch_s'] / 2:.2f} x the 2 s budget); total PSS {s['pss_mb']:.0f} MB "
        f"over {s['procs']} processes (= {s['pss_mb'] / 1024:.2f} x the 1 GB budget)"
    )


def codec_cost(size: int, n: int = 20000) -> tuple[float, float]:
    """Microseconds to encode and to decode one frame of about `size` bytes (best of 5)."""
    import timeit

    codec = OrGateSharing.wire.codec(b"k" * 32)
    msg = Controller(payload=Payload(weights=[0.5] * max(1, (size - 60) // 9), fitness=3.0))
    frame = codec.encode(1, msg, 0)
    enc = min(timeit.repeat(lambda: codec.encode(1, msg, 0, 7), number=n, repeat=5))
    dec = min(timeit.repeat(lambda: codec.decode(frame), number=n, repeat=5))
    return enc / n * 1e6, dec / n * 1e6


def _throughput() -> None:
    # Alternate the modes and take medians: a burst of tiny puts finishes in tens of ms, and
    # one disturbance on this machine changes it several-fold.
    with open_session(router_config(ZenohSettings(listen="tcp/127.0.0.1:0"))) as r:
        ep = router_locators(r)[0]
        for size, count in ((100, 60000), (2000, 20000)):
            runs = [throughput(ep, size, count) for _ in range(3)]
            med = {m: sorted(r[m] for r in runs)[1] for m in runs[0]}
            ratio = sorted(r["ours"] / r["raw"] for r in runs)[1]
            ratio_d = sorted(r["ours"] / r["raw-direct"] for r in runs)[1]
            enc, dec = codec_cost(size)
            print(
                f"throughput {size:>4} B: raw zenoh {med['raw']:,.0f} msg/s (direct callback "
                f"{med['raw-direct']:,.0f}), project transport {med['ours']:,.0f} msg/s (medians "
                f"of 3); ratio {ratio:.2f} x raw, {ratio_d:.2f} x raw with a direct callback"
            )
            print(
                f"  per message: raw zenoh put+callback {1e6 / med['raw']:.1f} us; the project's "
                f"codec alone {enc:.1f} us to encode+MAC, {dec:.1f} us to check+decode"
            )


def _soak(launcher, seconds: float) -> None:
    iters = int(seconds * 10)
    spec = RunSpec(
        100, "bcast", 0, 0, 0, run_seed(0, 100, 0), RunParams(until="cap", iterations=iters)
    )
    t0 = time.perf_counter()
    row = run_one(spec, runner=launcher.run)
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
        spec = RunSpec(80, scheme, x, 0, 0, run_seed(0, 80, 0), RunParams())
        t0 = time.perf_counter()
        row = run_one(spec, runner=launcher.run)
        print(
            f"one 80-node {scheme} run (x={x}, until converged): "
            f"{time.perf_counter() - t0:.1f} s wall (launch {row['launch_s']:.2f} s, "
            f"t90 {row['t90']}, gamma {row['gamma']:.1f}, eta {row['eta']})"
        )


def _robot_run(launcher, test_steps: int) -> tuple[dict, dict]:
    """One 100-robot S1 bcast run on zenoh and the same run on sim: (zenoh row, sim row)."""
    # As `tartarus learn --backend zenoh --robots 100 --sharing bcast` plans it (its period).
    cfg = learn_from_mapping(
        {"backend": "zenoh", "robots": 100, "sharing": "bcast", "test_steps": test_steps}
    )
    (spec,) = plan_learn(dataclasses.replace(cfg, runs=1))
    zen = learn_row(spec, launcher.run(LearningRobots(spec)), Bodies())
    backend = SimBackend(LearningRobots(spec))
    sim = learn_row(spec, backend.run(), Bodies())
    return zen, sim


def _robots(launcher) -> None:
    # CPU per robot-iteration with a one-step testing phase (training only), then a default run.
    zen, sim = _robot_run(launcher, test_steps=1)
    per = {
        k: r["cpu_s_per_node"] * 100 / r["evaluations"] * 1e3 for k, r in (("z", zen), ("s", sim))
    }
    print(
        f"100 robot processes (S1, bcast, simulated bodies): launch to all alive "
        f"{zen['launch_s']:.2f} s (= {zen['launch_s'] / 3:.2f} x the 3 s budget); CPU per "
        f"robot-iteration {per['z']:.2f} ms on zenoh vs {per['s']:.2f} ms on sim "
        f"(= {per['z'] / per['s']:.1f} x), training only; frames {zen['receives']} received "
        f"of {zen['sends']} sent, nodes at most {zen['max_lag']:.0f} iterations behind"
    )
    zen, sim = _robot_run(launcher, test_steps=1500)
    print(
        f"one 100-robot S1 run (200 iterations, 3 test episodes of 1500 steps): zenoh "
        f"{zen['wall_s']:.1f} s wall (period {zen['period']:g} s, launch {zen['launch_s']:.2f} s, "
        f"max lag {zen['max_lag']:.0f} iterations), sim {sim['wall_s']:.1f} s "
        f"(= {zen['wall_s'] / sim['wall_s']:.2f} x); antibodies per robot "
        f"{zen['antibodies']:.1f} vs {sim['antibodies']:.1f}"
    )


if __name__ == "__main__":
    main()
