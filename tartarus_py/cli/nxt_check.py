"""`tartarus nxt-check --device D|usb|bt:ADDRESS`: is this brick ready for a run? (the checks
are scenarios/nxt_check.py; docs/nxt.md, "nxt-check")."""

from __future__ import annotations

import argparse
import logging
import sys

from tartarus_py.config import ConfigError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "nxt-check",
        help="check an NXT brick before a run: sensors, motors, firmware, link speed",
        description="Connect to a brick and check it: name, address, firmware, battery and "
        "sleep timer; each sensor on its port (and, at a terminal, left from right); each "
        "motor's direction and speed; how the firmware keeps a tacho limit; the link's round "
        "trip and the --period to use. Exits 1 with one line per problem.",
    )
    p.add_argument(
        "--device",
        default="usb",
        help="a device file (/dev/rfcomm0, an emulator's path), usb, or bt:ADDRESS",
    )
    p.add_argument("--nxt-sensors", default="", help="the sensor map, as for tartarus learn")
    p.add_argument("--no-motors", action="store_true", help="do not turn the motors")
    p.add_argument("--debug", action="store_true", help="show nxt-python's own log")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.config.learn import check_nxt_sensors, valid_bt_address
    from tartarus_py.scenarios.nxt_body import BrickError, NxtBody, parse_sensors
    from tartarus_py.scenarios.nxt_check import checks

    if args.debug:  # nxt-python logs why each backend found nothing
        logging.basicConfig(level=logging.DEBUG, format="%(name)s: %(message)s")
        logging.getLogger("nxt").propagate = True
    if args.device.startswith("bt:") and not valid_bt_address(args.device[3:]):
        raise ConfigError(f"--device {args.device!r}: a Bluetooth address is six hex pairs")
    check_nxt_sensors(args.nxt_sensors, "nxt")
    ports = parse_sensors(args.nxt_sensors)
    try:
        body = NxtBody.connect(args.device, ports=ports, period=0.1, check_sensors=False)
    except BrickError as exc:
        raise ConfigError(str(exc)) from None
    ask = None
    if sys.stdin.isatty() and sys.stdout.isatty():

        def ask(prompt: str) -> None:
            input(f"  -> {prompt} ")

    with body:
        found = checks(body, ask, move=not args.no_motors)
    for f in found:
        print(f"{f.name:>12}: {f.seen}" if f.seen else f"{f.name:>12}:")
    problems = [f for f in found if f.problem]
    for f in problems:
        print(f"tartarus nxt-check: {f.name}: {f.problem}", file=sys.stderr)
    print("ready for a run" if not problems else f"{len(problems)} problems")
    return 1 if problems else 0
