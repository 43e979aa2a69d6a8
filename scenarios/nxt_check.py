"""What `tartarus nxt-check` measures on a brick before a lab trusts it with a run (docs/nxt.md,
"nxt-check"): who it is, its sensors, its motors, how its firmware keeps a tacho limit, and
how fast a control step can go over its link.

Each check takes a connected NxtBody and returns a `Finding` (what was seen, and a problem or
none); the command prints them and exits non-zero if any has a problem. Motors turn for half a
second each at most, with the body's own limits.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from tartarus_py.scenarios.nxt_body import NxtBody
from tartarus_py.scenarios.nxt_link import RESET_COUNT, raw_command
from tartarus_py.scenarios.nxt_sensors import sensor_problems, why

__all__ = ["Finding", "checks"]

STEP_REPLIES = 6  # round trips a control step waits for (scenarios/nxt_body.py)


@dataclass(frozen=True)
class Finding:
    """One check: its name, what it saw (one line), and what is wrong ('' if nothing)."""

    name: str
    seen: str
    problem: str = ""


def identity(body: NxtBody) -> Finding:
    b = body.brick
    name, address, _, _ = b.get_device_info()
    mv = body.check_battery()
    sleep = f"{body.sleep_ms // 60000} min" if body.sleep_ms else "never"
    seen = f"{name} at {address}, firmware {body.firmware}, battery {mv} mV, sleeps after {sleep}"
    problem = ""
    if body.sleep_ms and body.sleep_ms < 120_000:
        problem = "its sleep timer is under 2 minutes: set it longer (Settings > Sleep)"
    return Finding("brick", seen, problem)


def sensors(body: NxtBody, ask: Callable[[str], Any] | None) -> Finding:
    """Each sensor answering; with `ask` (a person at the robot), left told from right."""
    problems = sensor_problems(body)
    p = body.ports
    seen = (
        f"ultrasonic {p.us}, light left {p.ls_left} ({p.ls_left_kind}), light right "
        f"{p.ls_right} ({p.ls_right_kind}), colour {p.cs}"
    )
    if not problems and ask is not None:
        open_ = [body.brick.get_input_values(port)[7] for port in body._ls]
        ask("cover the LEFT light sensor with your hand and press Enter")
        covered = [body.brick.get_input_values(port)[7] for port in body._ls]
        left_drop, right_drop = open_[0] - covered[0], open_[1] - covered[1]
        if right_drop > left_drop:
            problems.append(f"{p.ls_left} and {p.ls_right} are swapped: the right one went dark")
        elif left_drop <= 2:
            problems.append(f"covering the left light sensor changed nothing ({open_} {covered})")
        seen += f"; left told from right (covered: {open_[0]} -> {covered[0]} %)"
    return Finding("sensors", seen, "; ".join(problems))


def motors(body: NxtBody) -> Finding:
    """Each motor forward at the power cap for half a second: its direction and speed."""
    seen, problems, rates = [], [], []
    for side, port in zip(("left", "right"), body._m, strict=True):
        cmd = (1.0, 0.0) if side == "left" else (0.0, 1.0)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.2:  # up to speed first
            body.step(*cmd)
        before, t1 = body.brick.get_output_state(port)[9], time.monotonic()
        while time.monotonic() - t1 < 0.3:
            body.step(*cmd)
        turned = body.brick.get_output_state(port)[9] - before
        rate = turned / (time.monotonic() - t1)
        body.stop()
        time.sleep(0.2)
        seen.append(f"{side} {port.name} {rate:+.0f} deg/s")
        if rate > 0:
            rates.append(rate)  # the slower wheel sets the pair's top speed
        if turned <= 0:
            why_ = "did not turn" if abs(turned) < 5 else "turns backward: swap its cable"
            problems.append(f"motor {port.name} ({side}) {why_} ({turned:+d} deg)")
        elif not 0.5 <= rate / body._deg_full <= 2.0:
            problems.append(
                f"motor {port.name} turns at {rate:.0f} deg/s, the body assumes "
                f"{body._deg_full:.0f}: a wheel or gear other than the paper's"
            )
    assumed = f"(the body assumes {body._deg_full:.0f} deg/s at the cap"
    if rates:
        assumed += f"; for this robot give --nxt-speed {min(rates):.0f}"
    assumed += ")"
    return Finding("motors", ", ".join(seen) + " " + assumed, "; ".join(problems))


def tacho_limits(body: NxtBody) -> Finding:
    """How this firmware keeps a limit: two limits 0.1 s apart without a reset, then with."""
    b, port, m = body.brick, body._m[0], body._motor

    def run(reset: bool) -> int:
        start = b.get_output_state(port)[9]
        for k, limit in enumerate((180, 30)):
            if reset or k == 0:  # both start from a reset count: only the second differs
                raw_command(b, RESET_COUNT, port.value)
            b.set_output_state(
                port, body.power_cap, m.Mode.ON, m.RegulationMode.SPEED, 0, m.RunState.RUNNING,
                limit,
            )  # fmt: skip
            time.sleep(0.1)
        time.sleep(1.5)
        turned = b.get_output_state(port)[9] - start
        body.stop()
        return turned

    adds, resets = run(False), run(True)
    seen = (
        f"180 then 30 degrees 0.1 s later: {adds} turned without a count reset before the "
        f"second (the firmware adds limits up), {resets} with one (the body's way)"
    )
    problem = ""
    if resets >= 180:
        problem = f"a count reset did not bound the second limit ({resets} degrees)"
    return Finding("tacho limits", seen, problem)


def latency(body: NxtBody, rounds: int = 30) -> Finding:
    """Round trips (keep-alives) and what they allow: steps per second and a --period."""
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        body.brick.keep_alive()
        times.append(time.perf_counter() - t)
    times.sort()
    mean, p95 = statistics.fmean(times), times[min(len(times) - 1, math.ceil(0.95 * rounds) - 1)]
    step = STEP_REPLIES * p95
    period = max(0.1, math.ceil(1.5 * step / 0.05) * 0.05)
    seen = (
        f"round trip mean {mean * 1000:.1f} ms, p95 {p95 * 1000:.1f}, max {times[-1] * 1000:.1f}: "
        f"a step about {step * 1000:.0f} ms, {1 / step:.0f} steps/s; use --period {period:g}"
    )
    problem = "" if period <= 0.5 else f"a step takes {step:.2f} s: too slow a link for a robot"
    return Finding("link", seen, problem)


def checks(
    body: NxtBody, ask: Callable[[str], Any] | None = None, move: bool = True
) -> list[Finding]:
    """Every check, in order; one that fails with an error is a finding with that error."""
    out = []
    steps: list[tuple[str, Callable[[], Finding]]] = [
        ("brick", lambda: identity(body)),
        ("sensors", lambda: sensors(body, ask)),
        ("link", lambda: latency(body)),
    ]
    if move:
        steps += [("motors", lambda: motors(body)), ("tacho limits", lambda: tacho_limits(body))]
    for name, check in steps:
        try:
            out.append(check())
        except Exception as exc:  # noqa: BLE001 - the brick's or the transport's
            out.append(Finding(name, "", f"the check stopped: {why(exc)}"))
    return out
