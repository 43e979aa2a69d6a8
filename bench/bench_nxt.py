"""Benchmark of the NXT control loop (issues 5 and 22): steps per second through the
unmodified nxt-python library against the emulated brick, all four sensors read and both
motors set every step, with no period to wait for; at the pty's own speed, and with each
reply delayed as a USB link (2 ms) and a Bluetooth link (30 ms per round trip) delay it.

Before and after in one process, in turn: `before` reads the ultrasonic as nxt-python's
`Ultrasonic.get_distance` does (an I2C write, status polls and a read: three round trips or
more); `after` is the body as it is (scenarios/nxt_body.py: the read asked for at the end of
the previous step, one round trip). The paper's robots ran at 10 Hz; issue 22 asks for 10 Hz
over USB-like latency and 5 Hz over Bluetooth-like latency.
Run: .venv/bin/python bench/bench_nxt.py [--seconds 4]
"""

from __future__ import annotations

import argparse
import os
import threading
import time

from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.nxt_body import NxtBody
from tartarus_py.scenarios.nxt_emulator import Brick, open_pty, serve


class Before(NxtBody):
    """The body with nxt-python's synchronous ultrasonic read (as before issue 22)."""

    def _distance(self) -> int:
        return self.us.get_distance()


def rate(cls: type[NxtBody], latency: float, seconds: float) -> tuple[float, float]:
    """(steps per second, replies per step) of `cls` against a brick `latency` s per reply."""
    arena = Arena(ArenaConfig())
    arena.reset(0, [(1.0, 0.5, 0.0)])
    brick = Brick(arena)
    replies = [0]
    handle = brick.handle

    def counted(telegram: bytes) -> bytes | None:
        reply = handle(telegram)
        replies[0] += reply is not None
        return reply

    brick.handle = counted  # type: ignore[method-assign]
    master, slave, path = open_pty()
    stop: list[int] = []
    server = threading.Thread(
        target=serve, args=(brick, master, lambda: bool(stop), latency), daemon=True
    )
    server.start()
    try:
        body = cls.connect(path, period=0.0, timeout=2.0)
        body.reset()
        steps, before = 0, replies[0]
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            body.step(0.6 if steps % 40 < 30 else -0.6, 0.6)
            steps += 1
        wall = time.perf_counter() - t0
        per_step = (replies[0] - before) / steps
        body.close()
    finally:
        stop.append(1)
        server.join(2)
        os.close(master)
        os.close(slave)
    return steps / wall, per_step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    args = ap.parse_args()
    print("control loop through nxt-python against the emulated brick (steps/s):")
    for name, latency, want in (("pty", 0.0, 10), ("USB-like", 0.002, 10), ("BT-like", 0.03, 5)):
        (b, rb), (a, ra) = rate(Before, latency, args.seconds), rate(NxtBody, latency, args.seconds)
        print(
            f"  {name:9} {latency * 1000:4.0f} ms/reply: before {b:6.1f} ({rb:.1f} replies/step), "
            f"after {a:6.1f} ({ra:.1f} replies/step) = {a / b:.2f} x before; "
            f"{a / want:.2f} x the {want} Hz asked"
        )


if __name__ == "__main__":
    main()
