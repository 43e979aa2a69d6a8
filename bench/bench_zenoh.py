"""Benchmark of the zenoh backend (issues 3, 9 and 12's figures), each next to its baseline
measured in the same command.

Parts (`--parts`, comma-separated):
- `launch`: 100 node processes, launch to all alive and total PSS;
- `cost`: CPU per node-iteration of a 100-node b-cast run on zenoh against the same run on
  the sim backend in this process, and its split by part (a second run, `--cpu-parts on`);
- `fast`: faster than real time, 100 nodes at --period 0.02 and 20 at 0.01, against sim
  (frames lost, gamma, eta, lag);
- `throughput`: the transport as a node runs it against raw zenoh-python with a channel
  handler and with a direct callback, 100 B and 2 KB (bench/transport.py), and the codec's
  microseconds per frame;
- `soak`: 100 nodes at 10 iterations/s for --soak seconds (lost = sends - receives);
- `runs`: one 80-node b-cast and one 80-node iPkt run, wall time;
- `robots`: 100 robot processes with simulated bodies against sim;
- `hosts`: 60 nodes over 3 host agents in network namespaces (each with its own router,
  chained over veth links; needs root), wall time against the same run from this launcher.
Run: .venv/bin/python bench/bench_zenoh.py [--soak 60] [--parts launch,cost,fast,throughput]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import threading
import time
from pathlib import Path

from tartarus_py.backends.sim import SimBackend
from tartarus_py.backends.zenoh.session import (
    open_session,
    router_config,
    router_locators,
)
from tartarus_py.config import RunParams, ZenohSettings, learn_from_mapping
from tartarus_py.experiments import resolve
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.robots.experiment import LearningRobots
from tartarus_py.experiments.robots.runs import Bodies, learn_row, plan_learn
from tartarus_py.experiments.sweep import PRELOAD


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
    spec = RunSpec.make(n, "bcast", params=RunParams(until="cap", iterations=30))
    row = run_one(spec, runner=launcher.run)
    stop.set()
    t.join()
    return {"launch_s": row["launch_s"], "pss_mb": peak["kb"] / 1024, "procs": peak["procs"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--soak", type=float, default=60.0, help="seconds of the 100-node soak")
    ap.add_argument(
        "--parts",
        default="launch,cost,fast,throughput,hosts",
        help="which parts to run, comma-separated "
        "(launch,cost,fast,throughput,hosts,soak,runs,robots)",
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
        if "cost" in parts:
            _cost(launcher)
        if "fast" in parts:
            _fast(launcher)
        if "throughput" in parts:
            _throughput()
        if "soak" in parts:
            _soak(launcher, args.soak)
        if "runs" in parts:
            _runs(launcher)
        if "robots" in parts:
            _robots(launcher)
        if "hosts" in parts:
            _hosts(launcher)


def _launch(launcher) -> None:
    # PSS in one run, launch times in three others: reading a hundred processes' smaps every
    # 0.2 s costs CPU the launch then waits for.
    s = swarm_launch_and_pss(launcher)
    times = []
    for r in range(1, 4):
        spec = RunSpec.make(100, "bcast", run=r, params=RunParams(until="cap", iterations=5))
        times.append(run_one(spec, runner=launcher.run)["launch_s"])
    launch = sorted(times)[1]
    print(
        f"100 node processes: launch to all alive {launch:.2f} s, median of 3 "
        f"({', '.join(f'{t:.2f}' for t in times)}; = {launch:.2f} x the 1 s target); total PSS "
        f"{s['pss_mb']:.0f} MB over {s['procs']} processes (= {s['pss_mb'] / 700:.2f} x the "
        f"0.7 GB target)"
    )


def _throughput() -> None:
    from transport import codec_cost, throughput

    # Alternate the receivers and take medians: a burst of puts finishes in tens of ms, and
    # one disturbance on this machine changes it several-fold.
    with open_session(router_config(ZenohSettings(listen="tcp/127.0.0.1:0"))) as r:
        ep = router_locators(r)[0]
        for size, count in ((100, 100_000), (2000, 30_000)):
            runs = [throughput(ep, size, count) for _ in range(3)]
            med = {m: sorted(x[m] for x in runs)[1] for m in runs[0]}
            ratio = sorted(x["ours"] / x["raw-channel"] for x in runs)[1]
            ratio_cb = sorted(x["ours"] / x["raw-callback"] for x in runs)[1]
            enc, dec = codec_cost(size)
            print(
                f"throughput {size:>4} B: the node's path {med['ours']:,.0f} msg/s "
                f"(= {med['ours'] / 200_000:.2f} x the 200,000 target); raw zenoh-python with a "
                f"channel handler {med['raw-channel']:,.0f}, with a direct callback "
                f"{med['raw-callback']:,.0f} (medians of 3); ratio {ratio:.2f} x raw with a "
                f"channel (target 0.35), {ratio_cb:.2f} x raw with a callback"
            )
            print(f"  codec: {enc:.1f} us to encode+MAC, {dec:.1f} us to check+decode a frame")


def _run_pair(launcher, n: int, period: float, iterations: int) -> tuple[dict, dict]:
    """One b-cast run of n nodes to the cap on zenoh (through `launcher`) and on sim."""
    p = RunParams(until="cap", iterations=iterations, period=period)
    spec = RunSpec.make(n, "bcast", params=p)
    return run_one(spec, runner=launcher.run), run_one(spec)


def _cost(launcher) -> None:
    from tartarus_py.backends.zenoh.launcher import ZenohLauncher

    # 0.05 s: the shortest period at which this machine keeps 100 nodes on time.
    zen, sim = _run_pair(launcher, 100, 0.05, 200)
    z, s = zen["cpu_us_per_iteration"], sim["cpu_us_per_iteration"]
    print(
        f"CPU per node-iteration, 100 nodes at --period 0.05 (200 iterations, b-cast): zenoh "
        f"{z:.0f} us (= {z / 250:.2f} x the 250 us target), sim {s:.0f} us in this process "
        f"(zenoh = {z / s:.1f} x sim; goal 5 x); of it zenoh's own threads "
        f"{zen['cpu_parts_us']['zenoh-threads']:.0f} us; max lag {zen['max_lag']:.1f}"
    )
    z_parts = dataclasses.replace(launcher.z, cpu_parts="on")
    with ZenohLauncher(z_parts, resolve=resolve, preload=PRELOAD, nodes=100) as split:
        zen, _ = _run_pair(split, 100, 0.05, 200)
    parts = zen["cpu_parts_us"]
    text = ", ".join(f"{k} {v:.0f}" for k, v in sorted(parts.items(), key=lambda kv: -kv[1]))
    print(
        f"  split (--cpu-parts on, {zen['cpu_us_per_iteration']:.0f} us in all, the readings "
        f"included): {text} us"
    )


def _fast(launcher) -> None:
    for n, period, iterations in ((100, 0.02, 300), (20, 0.01, 500)):
        zen, sim = _run_pair(launcher, n, period, iterations)
        lost = zen["sends"] - zen["receives"]
        eta = (
            f"eta {zen['eta']:.2f} vs {sim['eta']:.2f}"
            if zen["eta"] is not None and sim["eta"] is not None
            else f"eta {zen['eta']} vs {sim['eta']}"
        )
        print(
            f"faster than real time, {n} nodes at --period {period:g} ({iterations} iterations, "
            f"b-cast): {zen['sends']} sent, {zen['receives']} received, lost {lost}; gamma "
            f"{zen['gamma']:.1f} vs sim {sim['gamma']:.1f} "
            f"({(zen['gamma'] / sim['gamma'] - 1) * 100:+.1f} %, target within 5 %); {eta}; "
            f"max lag {zen['max_lag']:.1f} iterations; "
            f"{'complete' if zen['complete'] else 'incomplete: ' + '; '.join(zen['incomplete'])}"
            f"; CPU {zen['cpu_us_per_iteration']:.0f} us per node-iteration"
        )


def _soak(launcher, seconds: float) -> None:
    iters = int(seconds * 10)
    spec = RunSpec.make(100, "bcast", params=RunParams(until="cap", iterations=iters))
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
        spec = RunSpec.make(80, scheme, x)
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


def _hosts(launcher) -> None:
    import json
    import subprocess
    import sys
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from netns import hosted, in_ns, netns_reason

    why = netns_reason()
    if why is not None:
        print(f"hosts: skipped ({why})")
        return
    spec = RunSpec.make(60, "bcast", params=RunParams(until="cap", iterations=40))
    t0 = time.perf_counter()
    local = run_one(spec, runner=launcher.run)
    one = time.perf_counter() - t0
    env = {**os.environ, "TARTARUS_SWARM_KEY": "5a" * 32}
    with tempfile.TemporaryDirectory() as out, hosted(3, 20, env) as (ctl, _, endpoint, _):
        args = [
            "emulate", "--backend", "zenoh", "--connect", endpoint, "--hosts", "3",
            "--nodes", "60", "--runs", "1", "--schemes", "bcast", "--until", "cap",
            "--iterations", "40", "--quiet", "--out", out,
        ]  # fmt: skip
        t0 = time.perf_counter()
        proc = in_ns(ctl, *args, env=env)
        _, err = proc.communicate(timeout=300)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            raise subprocess.SubprocessError(err)
        row = json.loads((Path(out) / "runs.jsonl").read_text().splitlines()[0])
    print(
        f"60 nodes over 3 namespaced hosts (40 iterations, b-cast): {wall:.1f} s wall for the "
        f"whole command (hosts gathered, run, results written) against {one:.1f} s for the "
        f"same run from this launcher; gamma {row['gamma']:.1f} vs {local['gamma']:.1f}, "
        f"sends = receives: {row['sends'] == row['receives']}, complete: {row['complete']}"
    )


if __name__ == "__main__":
    main()
