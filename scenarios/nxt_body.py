"""The NXT body: the body contract (docs/architecture.md, "Bodies") on an NXT via nxt-python.

Motors on B (left) and C (right) at most at the paper's 70 % power; ultrasonic, two light
sensors in percent mode and the colour sensor on S1–S4 (configurable). Readings are mapped to
the paper's scales: ultrasonic 255 (no echo) and anything above 200 become 200; the NXT's
colour numbers (yellow is 4 there) become the paper's (yellow 3, anything else the default
7). Wheel speeds come from the motors' tachometers. Safety: the motors stop on `stop()`,
`close()`, leaving the context manager whatever happened, on SIGTERM (see `run_safely`) and by
a watchdog when `step()` is not called for `watchdog` seconds; the battery is read every
`battery_every` steps and below `low_battery_mv` the body stops and raises `LowBattery`. And
the brick stops on its own: every motor command carries a tacho limit (the degrees the wheel
turns in `hold` seconds at that power), so a robot whose controller dies (SIGKILL, a crashed
Pi, a Bluetooth link gone) rolls at most that far (docs/nxt.md, "Safety"). The firmware adds
each new limit to the running target (src/d_output.c, dOutputSetTachoLimit), so each limited
command follows an UPDATE_RESET_COUNT (direct command 0x21, firmware 1.29 on), and speeds are
read from the rotation count, which that reset leaves alone. A keep-alive every
KEEP_ALIVE_S brick seconds stops the brick's sleep timer from switching it off mid-run. A
brick that falls silent (a Bluetooth stall) has its link reopened, RETRY_S apart.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from tartarus_py.core.errors import TartarusError
from tartarus_py.scenarios.body import LS_MAX, US_MAX, Reading, check_commands
from tartarus_py.scenarios.nxt_link import (
    GIVE_UP_S,
    READ_TIMEOUT_S,
    RESET_COUNT,
    RETRY_S,
    LinkError,
    ask_distance,
    open_brick,
    raw_command,
    read_distance,
)
from tartarus_py.scenarios.nxt_sensors import (
    NxtPorts,
    map_colour,
    map_ultrasonic,
    parse_sensors,
    sensor_problems,
)
from tartarus_py.scenarios.nxt_sensors import why as _why

__all__ = [
    "GIVE_UP_S",
    "BrickError",
    "LowBattery",
    "NxtBody",
    "NxtPorts",
    "map_colour",
    "map_ultrasonic",
    "parse_sensors",
]

log = logging.getLogger(__name__)
# nxt-python logs a full traceback when a device fails to open; the body reports one line.
logging.getLogger("nxt").addHandler(logging.NullHandler())
logging.getLogger("nxt").propagate = False

WHEEL_DIAMETER = 0.056  # m
KEEP_ALIVE_S = 60.0  # brick seconds between keep-alives; the shortest sleep setting is 2 min


class BrickError(TartarusError, RuntimeError):
    """The brick cannot be reached or stopped answering (one-line message)."""


class LowBattery(BrickError):
    """The battery fell below the configured minimum; the motors were stopped."""


class NxtBody:
    """A robot behind `reset / step / stop / close`; `brick` is an nxt-python Brick."""

    def __init__(
        self,
        brick: Any,
        *,
        ports: NxtPorts | None = None,
        period: float = 0.1,
        power_cap: int = 70,
        watchdog: float = 1.0,
        battery_every: int = 50,
        low_battery_mv: int = 6500,
        v_max: float = 0.3,
        deg_per_s: float | None = None,
        hold: float = 0.5,
        time_scale: float = 1.0,
        check_sensors: bool = True,
        timeout: float = READ_TIMEOUT_S,
    ) -> None:
        """`hold`: seconds a command keeps the wheels turning if no other comes (at least
        five periods); `time_scale`: brick seconds per wall-clock second (an emulated brick
        may run faster than life; a real one is 1)."""
        import nxt.motor
        import nxt.sensor

        self.brick = brick
        p = ports or NxtPorts()
        self._m = (nxt.motor.Port[p.left], nxt.motor.Port[p.right])
        self._motor = nxt.motor
        self._sensor = nxt.sensor
        self.period, self.power_cap = period, power_cap
        self.watchdog, self.battery_every = watchdog, battery_every
        self.low_battery_mv = low_battery_mv
        # Wheel degrees per second at full command: as nxt-check measured it, or v_max's.
        self._deg_full = deg_per_s or v_max * power_cap / 100 * 360 / (math.pi * WHEEL_DIAMETER)
        # Brick-side bound of one command: degrees at full command in `hold` brick seconds.
        self._limit_full = self._deg_full * max(hold, 5 * period) * time_scale
        self.faults: Counter[str] = Counter()
        self.battery_mv: int | None = None
        self.steps = 0
        self.watchdog_stops = 0
        self._lock = threading.Lock()
        self._closed = False
        self._moving = False
        self._unstopped = False  # the last stop found the brick silent
        self.ports = p
        self._reopen: Callable[[], Any] | None = None  # set by connect: the link, again
        self.reconnects = 0
        self._setup_sensors()
        missing = sensor_problems(self) if check_sensors else []
        if missing:
            raise BrickError("sensors missing or wrong: " + "; ".join(missing))
        self.time_scale = time_scale
        self.timeout = timeout  # seconds of silence before a read gives up (connect sets it)
        self._silent = False
        try:
            self.sleep_ms = int(brick.keep_alive())  # its sleep setting (0: never)
            fw = brick.get_firmware_version()[1]
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None
        self.firmware = f"{fw[0]}.{fw[1]:02d}"
        if not self._resets_count():
            raise BrickError(
                f"the brick's firmware {self.firmware} has no UPDATE_RESET_COUNT (1.29 and later "
                "have it): each motor command's limit would add up and a robot whose controller "
                "dies would not stop; install LEGO's firmware 1.31"
            )
        self._kept = time.monotonic()
        self._us_asked = False
        self._last = time.monotonic()
        self._tacho = self._tachos()
        self._beat = time.monotonic()
        self._dog = threading.Thread(target=self._watch, name="nxt-watchdog", daemon=True)
        self._dog.start()

    # --- connecting --------------------------------------------------------------------------

    @classmethod
    def connect(
        cls, device: str | None = None, *, timeout: float = READ_TIMEOUT_S, **kw: Any
    ) -> NxtBody:
        """Open the brick on a device file (Bluetooth rfcomm, or the emulator's pty), usb,
        bt:ADDRESS, or find one over USB or Bluetooth; a device that is not a brick is a
        BrickError. A body so connected reopens its link when the brick falls silent."""
        try:
            brick = open_brick(device, timeout)
        except LinkError as exc:
            raise BrickError(str(exc)) from None
        try:
            brick.keep_alive()
        except Exception as exc:  # noqa: BLE001
            brick.close()
            raise BrickError(
                f"{device or 'the device'} does not answer as an NXT brick: {_why(exc)}"
            ) from None
        body = cls(brick, timeout=timeout, **kw)
        body._reopen = lambda: open_brick(device, timeout)
        return body

    # --- the contract ------------------------------------------------------------------------

    def reset(self, seed: int | None = None) -> Reading:
        """Stop, zero the tachometers and read the sensors (a real arena is not re-seeded)."""
        self.stop()
        with self._lock:
            self._tacho = self._tachos()
            self._last = time.monotonic()
        return self._read(0.0, 0.0)

    def step(self, left: float, right: float) -> Reading:
        check_commands(left, right)
        if self._closed:
            raise BrickError("the body is closed")
        try:
            return self._step(left, right)
        except BrickError:
            # A brick that fell silent, on a link this body can reopen: retried, then given up.
            if not self._silent or self._reopen is None or not self._reconnect():
                raise
            self._tacho = self._tachos()
            return self._step(left, right)

    def _step(self, left: float, right: float) -> Reading:
        self._beat = time.monotonic()
        self._set(round(left * self.power_cap), round(right * self.power_cap))
        # Hold the commands for one control period, then sense.
        wait = self._last + self.period - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        # Locked: the watchdog's stop() re-baselines these; an older count must not undo it.
        with self._lock:
            now = time.monotonic()
            elapsed = max(now - self._last, 1e-3)
            self._last = now
            tacho = self._tachos()
            speeds = [
                max(-1.0, min(1.0, (t - t0) / elapsed / self._deg_full))
                for t, t0 in zip(tacho, self._tacho, strict=True)
            ]
            self._tacho = tacho
        self.steps += 1
        if self.battery_every and self.steps % self.battery_every == 0:
            self.check_battery()
        if now - self._kept >= KEEP_ALIVE_S / self.time_scale:
            self._kept = now
            self._keep_alive()
        return self._read(*speeds)

    def stop(self) -> None:
        with self._lock:
            if self._closed:
                return
            try:
                self._set(0, 0, brake=True)
                # Output commands get no reply: a keep-alive (which does) returns only once
                # the brick has processed them, so "stopped" means stopped.
                if not self._silent:
                    self.brick.keep_alive()
                    # Speeds are measured from here: the next reading says how the wheels
                    # turned since they were stopped, not how they turned before.
                    self._tacho = self._tachos()
                    self._last = time.monotonic()
                self._unstopped = False
            except Exception:  # noqa: BLE001 - BrickError or the transport's own
                # Said once while it lasts: the watchdog tries again every 50 ms meanwhile.
                say = log.debug if self._unstopped else log.warning
                say("could not stop the motors: the brick does not answer")
                self._unstopped = True

    def close(self) -> None:
        self.stop()
        with self._lock:
            if not self._closed:
                self._closed = True
                try:
                    self.brick.close()
                except Exception:  # noqa: BLE001 - closing anyway
                    pass

    def __enter__(self) -> NxtBody:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def health(self) -> dict[str, Any]:
        """How the brick is (ReportsHealth): for the robot's record in the results row."""
        return {
            "battery_mv": self.battery_mv,
            "faults": dict(sorted(self.faults.items())),
            "watchdog_stops": self.watchdog_stops,
            "reconnects": self.reconnects,
            "firmware": self.firmware,
            "sleep_ms": self.sleep_ms,
        }

    # --- safety ------------------------------------------------------------------------------

    def check_battery(self) -> int:
        try:
            mv = int(self.brick.get_battery_level())
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None
        self.battery_mv = mv
        log.info("battery %d mV", mv)
        if mv < self.low_battery_mv:
            self.stop()
            raise LowBattery(f"battery at {mv} mV, below {self.low_battery_mv} mV: motors stopped")
        return mv

    def _watch(self) -> None:
        while not self._closed:
            time.sleep(min(0.05, self.watchdog / 4))
            if self._moving and time.monotonic() - self._beat > self.watchdog:
                # A robot waiting for its swarm's next iteration is stopped too: said once,
                # then only counted (watchdog_stops, in the robot's record).
                say = log.warning if not self.watchdog_stops else log.debug
                say("no step for %.1f s: motors stopped (counted, said once)", self.watchdog)
                self.watchdog_stops += 1
                self.stop()

    # --- the brick ---------------------------------------------------------------------------

    def _setup_sensors(self) -> None:
        """The sensors' nxt-python objects on this brick, and the light inputs' modes."""
        import nxt.sensor
        from nxt.sensor.generic import Color, Ultrasonic

        p, brick = self.ports, self.brick
        try:
            self.us = Ultrasonic(brick, nxt.sensor.Port[p.us], check_compatible=False)
            self._ls = (nxt.sensor.Port[p.ls_left], nxt.sensor.Port[p.ls_right])
            T = nxt.sensor.Type
            for port, kind in zip(self._ls, (p.ls_left_kind, p.ls_right_kind), strict=True):
                typ = T.COLOR_NONE if kind == "colour" else T.LIGHT_INACTIVE
                brick.set_input_mode(port, typ, nxt.sensor.Mode.PERCENT)
            self.cs = Color(brick, nxt.sensor.Port[p.cs])
        except Exception as exc:  # noqa: BLE001 - whatever the transport raised
            raise BrickError(f"cannot set up the brick's sensors: {_why(exc)}") from None

    def _reconnect(self) -> bool:
        """A brick gone silent (a Bluetooth stall): reopen the link, waiting longer each time
        (RETRY_S), and set it up again; False once every try failed."""
        for wait in RETRY_S:
            time.sleep(wait)
            with self._lock:
                try:
                    self.brick.close()
                except Exception:  # noqa: BLE001 - it is being replaced
                    pass
                try:
                    assert self._reopen is not None
                    self.brick = self._reopen()
                    for _ in range(2):  # a late reply to the old link's last question
                        try:
                            self.brick.keep_alive()
                            break
                        except Exception:  # noqa: BLE001 - ProtocolError: a stale reply
                            continue
                    else:
                        continue
                    self._silent, self._us_asked = False, False
                    self._setup_sensors()
                except (LinkError, BrickError, OSError):
                    continue
            self.reconnects += 1
            log.warning("the brick was silent: link reopened (%d)", self.reconnects)
            return True
        return False

    def _lost(self, exc: BaseException) -> BrickError:
        """The brick stopped answering: say so in one line, and let `stop` not wait for a
        reply that will not come (it would double the time to notice)."""
        self._silent = True
        short = isinstance(exc, struct.error) or "unpack requires" in str(exc)
        what = f"no answer within {self.timeout:g} s" if short else _why(exc)
        return BrickError(f"the brick stopped answering: {what}")

    def _resets_count(self) -> bool:
        """Whether the brick takes UPDATE_RESET_COUNT (asked once, with a reply)."""
        try:
            return raw_command(self.brick, RESET_COUNT, self._m[0].value, reply=True)
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None

    def _distance(self) -> int:
        """The distance asked for at the end of the last step, and the next one asked for
        (nxt_link.py `read_distance`: one round trip a step, the reading one step old)."""
        port = self.us._port
        if not self._us_asked:
            ask_distance(self.brick, port)
        data = read_distance(self.brick, port)
        ask_distance(self.brick, port)
        self._us_asked = True
        if not data:
            self.faults["ultrasonic"] += 1
            return int(US_MAX)
        return data[-1]

    def _keep_alive(self) -> None:
        try:
            self.brick.keep_alive()
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None

    def _set(self, left: int, right: int, brake: bool = False) -> None:
        m = self._motor
        mode = m.Mode.ON | m.Mode.BRAKE if brake or (left == 0 and right == 0) else m.Mode.ON
        try:
            for port, power in zip(self._m, (left, right), strict=True):
                # The firmware stops a motor at its tacho target, and adds each new limit to
                # it: the count and the target are reset first (no reply), so this command's
                # limit counts from here. No command, no motion after `hold`.
                share = abs(power) / self.power_cap
                limit = math.ceil(share * self._limit_full) + 1 if power else 0
                if power:
                    raw_command(self.brick, RESET_COUNT, port.value)
                reg = m.RegulationMode.SPEED if power else m.RegulationMode.IDLE
                self.brick.set_output_state(port, power, mode, reg, 0, m.RunState.RUNNING, limit)
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None
        self._moving = bool(left or right)

    def _tachos(self) -> list[int]:
        try:
            # The rotation count: the tacho count is reset with every limited command.
            return [self.brick.get_output_state(p)[9] for p in self._m]
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None

    def _read(self, speed_left: float, speed_right: float) -> Reading:
        try:
            cm = self._distance()
            ls = [self.brick.get_input_values(p)[7] for p in self._ls]  # scaled value
            colour = int(self.cs.get_valid_input_values().scaled_value)
        except Exception as exc:  # noqa: BLE001
            raise self._lost(exc) from None
        # Out-of-range readings are counted faults, clamped into the scale.
        if not 0 <= cm <= 255:
            self.faults["ultrasonic"] += 1
        for i, v in enumerate(ls):
            if not 0 <= v <= LS_MAX:
                self.faults["light"] += 1
                ls[i] = min(max(v, 0), LS_MAX)
        if not 0 <= colour <= 17:
            self.faults["colour"] += 1
        sl, sr = speed_left, speed_right
        return Reading(map_ultrasonic(cm), float(ls[0]), float(ls[1]), map_colour(colour), sl, sr)
