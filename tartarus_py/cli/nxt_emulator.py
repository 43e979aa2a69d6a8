"""`tartarus nxt-emulator`: an emulated NXT brick on a pseudo-terminal (the brick itself is
scenarios/nxt_emulator.py): its flags, checked in one line each, and the serving loop."""

from __future__ import annotations

import json
import math
import os
import sys

from tartarus_py.scenarios import nxt_emulator as emulator
from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.nxt_emulator import Brick, open_pty, serve

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """`tartarus nxt-emulator`: print the device path, serve until Ctrl-C or SIGTERM."""
    import argparse
    import signal

    doc = emulator.__doc__ or ""
    first = " ".join(doc.split("\n\n")[0].split())  # the first paragraph, whole
    ap = argparse.ArgumentParser(prog="tartarus nxt-emulator", description=first)
    ap.add_argument("--seed", type=int, default=0, help="arena seed (pucks, start, noise)")
    ap.add_argument("--pucks", type=int, default=10, help="pucks in the arena")
    ap.add_argument(
        "--time-scale", type=float, default=1.0, help="arena seconds per wall-clock second"
    )
    ap.add_argument("--battery-mv", type=int, default=8000, help="battery voltage reported")
    ap.add_argument(
        "--battery-drain", type=float, default=0.0, help="battery discharge, mV per arena second"
    )
    ap.add_argument("--start", default="", help="robot pose 'x,y[,heading degrees]'")
    ap.add_argument(
        "--latency-ms", type=float, default=0.0,
        help="milliseconds before each reply: a Bluetooth round trip is about 30, USB about 2",
    )  # fmt: skip
    ap.add_argument(
        "--sleep-minutes", type=int, default=10,
        help="the brick's sleep timer: off after this long without a keep-alive (0: never)",
    )  # fmt: skip
    ap.add_argument(
        "--firmware", default="1.31", choices=("1.28", "1.29", "1.31"),
        help="firmware version it reports (1.28 has no UPDATE_RESET_COUNT)",
    )  # fmt: skip
    ap.add_argument(
        "--arena",
        default="{}",
        help="the world as JSON of the arena's settings, e.g. '{\"lamp_height\": 0.3}' "
        "(tartarus learn --body emulated-nxt passes its run's)",
    )
    args = ap.parse_args(argv)
    ranges = [  # flag, holds, what it must be
        ("--time-scale", args.time_scale > 0 and math.isfinite(args.time_scale), "> 0"),
        ("--pucks", 0 <= args.pucks <= 1000, "between 0 and 1000"),
        ("--battery-mv", 0 <= args.battery_mv <= 65535, "between 0 and 65535 (an unsigned word)"),
        ("--battery-drain", 0 <= args.battery_drain < math.inf, "finite and >= 0"),
        ("--seed", 0 <= args.seed < 2**63, "between 0 and 2**63 - 1"),
        ("--latency-ms", 0 <= args.latency_ms <= 2000, "between 0 and 2000"),
        ("--sleep-minutes", 0 <= args.sleep_minutes <= 600, "between 0 and 600"),
    ]
    for flag, holds, what in ranges:
        if not holds:
            value = getattr(args, flag[2:].replace("-", "_"))
            print(f"tartarus nxt-emulator: error: {flag} {value}: must be {what}", file=sys.stderr)
            return 2
    try:
        world = json.loads(args.arena)
        if not isinstance(world, dict):
            raise ValueError("expected a JSON object")
        cfg = ArenaConfig(**{**world, "pucks_min": args.pucks, "pucks_max": args.pucks})
    except (ValueError, TypeError) as exc:
        print(f"tartarus nxt-emulator: error: --arena: {exc}", file=sys.stderr)
        return 2
    arena = Arena(cfg)
    poses = None
    if args.start:
        try:
            v = [float(s) for s in args.start.split(",")]
            poses = [(v[0], v[1], math.radians(v[2]) if len(v) > 2 else 0.0)]
            arena.reset(args.seed, poses)
        except (ValueError, IndexError) as exc:
            print(f"tartarus nxt-emulator: error: --start: {exc}", file=sys.stderr)
            return 2
    else:
        arena.reset(args.seed)
    brick = Brick(
        arena,
        time_scale=args.time_scale,
        battery_mv=args.battery_mv,
        battery_drain_mv_per_s=args.battery_drain,
        sleep_minutes=args.sleep_minutes,
        firmware=tuple(int(v) for v in args.firmware.split(".")),  # type: ignore[arg-type]
    )
    master, slave, path = open_pty()
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    print(path, flush=True)
    try:
        serve(brick, master, lambda: bool(stopping), args.latency_ms / 1000)
    except KeyboardInterrupt:
        pass
    finally:
        os.close(master)
        os.close(slave)
    return 0
