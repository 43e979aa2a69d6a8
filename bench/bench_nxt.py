"""Benchmark of the NXT control loop (issue 5's figure): steps per second through the
unmodified nxt-python library against the emulated brick, all four sensors read and both
motors set every step, with no period to wait for; and where a step's time goes.

The paper's robots ran at 10 Hz; the ratio printed is the rate against those 10 steps/s.
Run: .venv/bin/python bench/bench_nxt.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from collections import defaultdict

from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.nxt_body import NxtBody
from tartarus_py.scenarios.nxt_emulator import Brick, open_pty, serve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    arena = Arena(ArenaConfig())
    arena.reset(0, [(1.0, 0.5, 0.0)])
    brick = Brick(arena)
    master, slave, path = open_pty()
    stop = []
    server = threading.Thread(target=serve, args=(brick, master, lambda: bool(stop)), daemon=True)
    server.start()
    body = NxtBody.connect(path, period=0.0)
    # Time each part of a step by wrapping the brick's calls.
    spent: dict[str, float] = defaultdict(float)
    calls: dict[str, int] = defaultdict(int)
    raw = body.brick
    for name in (
        "set_output_state",
        "get_output_state",
        "get_input_values",
        "ls_write",
        "ls_get_status",
        "ls_read",
        "get_battery_level",
    ):
        fn = getattr(raw, name)

        def timed(*a, _fn=fn, _name=name, **k):
            t = time.perf_counter()
            try:
                return _fn(*a, **k)
            finally:
                spent[_name] += time.perf_counter() - t
                calls[_name] += 1

        setattr(raw, name, timed)
    body.reset()
    steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < args.seconds:
        body.step(0.6 if steps % 40 < 30 else -0.6, 0.6)
        steps += 1
    wall = time.perf_counter() - t0
    body.close()
    stop.append(1)
    server.join(2)
    os.close(master)
    os.close(slave)
    rate = steps / wall
    print(
        f"control loop through nxt-python against the emulated brick: {rate:,.0f} steps/s "
        f"= {rate / 10:.1f} x the paper's 10 Hz ({steps} steps in {wall:.1f} s, "
        f"{1000 / rate:.2f} ms per step)"
    )
    accounted = sum(spent.values())
    print("where a step's time goes (per step):")
    for name, s in sorted(spent.items(), key=lambda kv: -kv[1]):
        print(f"  {1000 * s / steps:6.2f} ms  {name} ({calls[name] / steps:.1f} calls)")
    rest = wall - accounted
    print(
        f"  {1000 * rest / steps:6.2f} ms  everything else (nxt-python's sleeps between "
        "I2C polls, the learner's side of the body)"
    )


if __name__ == "__main__":
    main()
