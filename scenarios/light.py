"""The arena's light: a lamp over the centre and the robot's two light sensors
(docs/interpretations.md, "The light").

'bulb' (the default since issue 20): the paper's incandescent bulb "fixed at some minimum
height" over the centre, a point source at `lamp_height` above the sensors. A sensor's
irradiance is its response to the angle θ between its axis (level, `ls_angle` to the side of
the heading) and the lamp, over the squared 3-D distance r²: cos θ / r² for a flat detector
('cosine'), or (1 + cos θ) / 2r² ('cardioid'). Readings are normalised so that the darkest
irradiance any sensor meets in the lit arena reads 0 and the brightest 100: the paper's "high
and low values were decided based on the size of the arena". With the light off they read 0.

'flat': the model before issue 20, brightness 1 / (1 + (d / light_d0)²) over an ambient 5,
with gain (1 + cos)/2 in the floor's plane; kept to show what it paid for and as a
sensitivity factor. Only arithmetic and agents/portable.py's sine and cosine: the same bits
on every machine.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

from tartarus_py.agents.portable import sincos
from tartarus_py.scenarios.body import LS_MAX

if TYPE_CHECKING:
    from tartarus_py.scenarios.arena import ArenaConfig

__all__ = ["MODELS", "RESPONSES", "light_range", "mean_on", "off_level", "readings", "threshold"]

MODELS = ("bulb", "flat")
RESPONSES = ("cosine", "cardioid")


def _gain(c: ArenaConfig, cos: float) -> float:
    """A light sensor's response to light arriving at angle θ to its axis (cos θ given)."""
    if c.ls_response == "cosine":
        return cos if cos > 0.0 else 0.0
    return 0.5 * (1.0 + cos)


def off_level(c: ArenaConfig) -> float:
    """What a light sensor reads with the light off, before noise."""
    return c.ambient if c.light_model == "flat" else 0.0


def readings(
    c: ArenaConfig,
    x: float,
    y: float,
    sh: float,
    ch: float,
    sa: float,
    ca: float,
    span: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """(left, right) with the light on, before noise, of a robot at (x, y) whose heading has
    sine `sh` and cosine `ch`; `sa`, `ca`: the sine and cosine of ls_angle; `span`: the
    config's `light_range`, if the caller keeps it (every control step reads the light)."""
    dx, dy = c.size / 2 - x, c.size / 2 - y
    d2 = dx * dx + dy * dy
    # each sensor's axis: the heading turned by ls_angle to its side
    lx, ly = ch * ca - sh * sa, sh * ca + ch * sa
    rx, ry = ch * ca + sh * sa, sh * ca - ch * sa
    if c.light_model == "flat":
        b = (LS_MAX - c.ambient) / (1.0 + d2 / (c.light_d0 * c.light_d0))
        if d2 <= 1e-12:
            return c.ambient + b, c.ambient + b
        dist = math.sqrt(d2)
        # gain (1 + cos(angle to the light)) / 2, in the floor's plane
        left = c.ambient + b * 0.5 * (1 + (dx * lx + dy * ly) / dist)
        right = c.ambient + b * 0.5 * (1 + (dx * rx + dy * ry) / dist)
        return left, right
    lo, hi = span if span is not None else light_range(c)
    r2 = d2 + c.lamp_height * c.lamp_height
    r = math.sqrt(r2)
    # the sensors' axes are level and the lamp is above them: cos θ = (d · axis) / r
    left = LS_MAX * (_gain(c, (dx * lx + dy * ly) / r) / r2 - lo) / (hi - lo)
    right = LS_MAX * (_gain(c, (dx * rx + dy * ry) / r) / r2 - lo) / (hi - lo)
    return left, right


@functools.lru_cache(maxsize=64)
def light_range(c: ArenaConfig) -> tuple[float, float]:
    """'bulb': the darkest and brightest irradiance a light sensor meets in the lit arena,
    which readings are normalised between. A sensor's response grows with the cosine of its
    angle to the lamp, so over headings it is brightest with its axis turned to the lamp and
    darkest turned away; over positions, at a distance from below the lamp to the arena's
    farthest corner."""
    reach = math.sqrt(2.0) * (c.size / 2 - c.robot_radius)
    h2 = c.lamp_height * c.lamp_height
    lo, hi = math.inf, -math.inf
    n = 20_000
    for k in range(n + 1):
        d = reach * k / n
        r2 = d * d + h2
        cos = d / math.sqrt(r2)  # the axis level, turned to (or from) the lamp
        lo = min(lo, _gain(c, -cos) / r2)
        hi = max(hi, _gain(c, cos) / r2)
    if c.ls_response == "cosine" and c.lamp_height / math.sqrt(2.0) <= reach:
        # cos θ / r² = d / r³ peaks at d = h/√2, exactly
        d = c.lamp_height / math.sqrt(2.0)
        r2 = d * d + h2
        hi = max(hi, d / math.sqrt(r2) / r2)
    return lo, hi


@functools.lru_cache(maxsize=64)
def mean_on(c: ArenaConfig) -> float:
    """The mean of max(LS) over the lit arena, noise-free. 'bulb': robot positions on a
    21 x 21 grid inside the walls, headings every 10°. 'flat': a 15 x 15 grid, where the
    larger of the two sideways sensors' gains averages 0.5 + 1/π over headings."""
    lo, hi = c.robot_radius, c.size - c.robot_radius
    values = []
    if c.light_model == "flat":
        for a in range(15):
            for b in range(15):
                x, y = lo + (hi - lo) * a / 14, lo + (hi - lo) * b / 14
                d2 = (x - c.size / 2) ** 2 + (y - c.size / 2) ** 2
                bright = (LS_MAX - c.ambient) / (1.0 + d2 / c.light_d0**2)
                values.append(c.ambient + bright * (0.5 + 1 / math.pi))
        return math.fsum(values) / len(values)
    sa, ca = sincos(math.radians(c.ls_angle))
    for a in range(21):
        for b in range(21):
            x, y = lo + (hi - lo) * a / 20, lo + (hi - lo) * b / 20
            for k in range(36):
                sh, ch = sincos(math.tau * k / 36)
                values.append(max(readings(c, x, y, sh, ch, sa, ca)))
    return math.fsum(values) / len(values)


def threshold(c: ArenaConfig, mode: str = "halfway") -> float:
    """b_light's threshold: halfway between the light-off level and the mean light-on level
    of max(LS) over the arena (docs/interpretations.md: the literal mean would call half the
    lit arena dark); `mode="mean"` gives that mean, the paper's literal wording."""
    on = mean_on(c)
    return on if mode == "mean" else 0.5 * (off_level(c) + on)
