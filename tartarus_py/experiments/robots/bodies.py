"""The body a robot node drives, from what its process knows (docs/nxt.md).

`local` settings (`tartarus_py.core.experiment.Experiment.build_node`): `body` 'sim' (an arena
of its own; the default), 'nxt' (a brick over nxt-python at `device`, found over USB or
Bluetooth when empty, its sensors on the ports `sensors` names) or a body plugin's name
(core/plugins.py), `time_scale` (arena seconds per wall-clock second) and, for 'nxt',
`speed` (a wheel's degrees per second at the power cap, --nxt-speed). A simulated
body runs as fast as the machine allows unless a time scale is given; an NXT's control period
is the arena's step divided by the time scale (an emulated brick runs faster than real time).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from tartarus_py.core import plugins
from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.body import Reading, Wrapper
from tartarus_py.scenarios.sim_body import SimBody

__all__ = ["Paced", "check_bricks", "make_body"]


def check_bricks(devices: list[str], sensors: str = "") -> None:
    """Open and close every brick once, so that a device that is not an NXT brick, or a
    sensor missing from it, is one line (BrickError) before anything is written."""
    from tartarus_py.scenarios.nxt_body import NxtBody, parse_sensors

    for device in devices:
        NxtBody.connect(device, ports=parse_sensors(sensors)).close()


def make_body(local: Mapping[str, Any], arena: ArenaConfig) -> tuple[Any, str]:
    """(body, its kind) for a robot node; an NXT that cannot be reached raises BrickError."""
    kind = local.get("body", "sim")
    scale = local.get("time_scale")
    if kind == "nxt":
        from tartarus_py.scenarios.nxt_body import NxtBody, parse_sensors

        period = arena.dt / (scale or 1.0)
        ports = parse_sensors(local.get("sensors") or "")
        body = NxtBody.connect(
            local.get("device") or None, period=period, time_scale=scale or 1.0, ports=ports,
            deg_per_s=local.get("speed"),
        )  # fmt: skip
        return body, "nxt"
    if kind != "sim":  # a body plugin (core/plugins.py): named after its plugin
        return plugins.load("bodies", kind)(local, arena), kind
    body = SimBody(Arena(arena))
    if scale:
        return Paced(body, arena.dt / scale), "sim"
    return body, "sim"


class Paced(Wrapper):
    """A simulated body held to a control period in wall-clock time, as a robot is."""

    def __init__(self, body: SimBody, period: float) -> None:
        super().__init__(body)
        self.period = period
        self._last = time.monotonic()

    def reset(self, seed: int | None = None) -> Reading:
        self._last = time.monotonic()
        return self.body.reset(seed)

    def step(self, left: float, right: float) -> Reading:
        wait = self._last + self.period - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        self._last = time.monotonic()
        return self.body.step(left, right)
