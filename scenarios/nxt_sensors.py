"""The sensors an NXT robot carries, and on which ports (docs/nxt.md, "Sensor kits"): the map
`--nxt-sensors` gives, and a check at start that names each missing or wrong sensor by port
and kind, instead of a reading failing later as "InvalidReading" or an I2C timeout."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from tartarus_py.scenarios.body import CS_DEFAULT, CS_PUCK, US_MAX

__all__ = ["NxtPorts", "map_colour", "map_ultrasonic", "parse_sensors", "sensor_problems", "why"]

NXT_YELLOW = 4
OPEN_CIRCUIT = 1020  # an analog port with nothing in it reads (nearly) the ADC's 1023


@dataclass(frozen=True)
class NxtPorts:
    """Which port holds which part. A light input is a light sensor (`light`, NXT 1.0 and
    the education kits) or a colour sensor measuring ambient light (`colour`, NXT 2.0)."""

    left: str = "B"
    right: str = "C"
    us: str = "S1"
    ls_left: str = "S2"
    ls_right: str = "S3"
    cs: str = "S4"
    ls_left_kind: str = "light"
    ls_right_kind: str = "light"


_ROLES = {"us": "us", "light-left": "ls_left", "light-right": "ls_right", "colour": "cs"}
_PORTS = ("S1", "S2", "S3", "S4")


def parse_sensors(text: str) -> NxtPorts:
    """`--nxt-sensors`: 'us=S1,light-left=S2,light-right=S3,colour=S4' (any of them; the rest
    keep their ports); a light input on a colour sensor: 'light-left=S2:colour'. ValueError
    says what is wrong, in one line."""
    fields: dict[str, str] = {}
    for item in (x.strip() for x in text.split(",") if x.strip()):
        role, eq, where = item.partition("=")
        port, _, kind = where.partition(":")
        if role not in _ROLES or not eq:
            raise ValueError(f"{item!r}: a sensor is one of {', '.join(_ROLES)}, as role=PORT")
        if port not in _PORTS:
            raise ValueError(f"{item!r}: a sensor port is S1, S2, S3 or S4")
        if kind and (not role.startswith("light") or kind not in ("light", "colour")):
            raise ValueError(f"{item!r}: only a light input has a kind, light or colour")
        fields[_ROLES[role]] = port
        if kind:
            fields[_ROLES[role] + "_kind"] = kind
    ports = NxtPorts(**fields)
    used = [ports.us, ports.ls_left, ports.ls_right, ports.cs]
    if len(set(used)) < 4:
        raise ValueError(f"{text!r}: two sensors on one port ({', '.join(used)})")
    return ports


def why(exc: BaseException) -> str:
    """An exception as one line (nxt-python's messages may run over several)."""
    text = str(exc) or type(exc).__name__
    return text.splitlines()[0]


def sensor_problems(body: Any) -> list[str]:
    """Each sensor `body` (an NxtBody, its sensors set up) needs that is missing or wrong,
    named by port and kind; [] when all answer."""
    p, brick, out = body.ports, body.brick, []
    try:
        kind = body.us.get_sensor_info().sensor_type
        if kind != "Sonar":
            out.append(f"{p.us}: a {kind!r} sensor answers where the ultrasonic should be")
    except Exception as exc:  # noqa: BLE001 - nxt-python's I2C errors, the transport's
        out.append(f"{p.us}: no ultrasonic sensor answers ({why(exc)})")
    kinds = (p.ls_left_kind, p.ls_right_kind)
    lights = zip(body._ls, (p.ls_left, p.ls_right), kinds, strict=True)
    for port, name, kind in lights:
        v = brick.get_input_values(port)  # port, valid, calibrated, type, mode, raw, ...
        if kind == "light" and v[5] >= OPEN_CIRCUIT:
            out.append(f"{name}: no light sensor (the port reads an open circuit)")
        elif kind == "colour" and not v[1]:
            out.append(f"{name}: no colour sensor answers in light mode")
    try:
        body.cs.get_valid_input_values()
    except Exception:  # noqa: BLE001 - InvalidReading: it never became valid
        out.append(f"{p.cs}: no colour sensor answers (nothing there, or an NXT 1.0 light sensor)")
    return out


def map_ultrasonic(cm: int) -> float:
    """NXT ultrasonic centimetres to the paper's 0–200 (255 = no echo = far)."""
    return float(min(max(cm, 0), int(US_MAX)))


def map_colour(nxt_colour: int) -> int:
    """The NXT colour sensor's number to the paper's scale: yellow 3, everything else 7."""
    return CS_PUCK if nxt_colour == NXT_YELLOW else CS_DEFAULT
