"""Scripted reference policies for the reward audit (scenarios/audit.py): what the paper's
robots were to do (phototaxis, carrying a puck to the light, repelling pucks in the dark) and
what they were not (cruising, spinning, standing still, holding a puck anywhere).

Each acts from the arena's ground truth and the robot's reading: the audit asks whether a
behaviour is paid for, not whether it can be learned. `variants` are the settings tried; the
audit keeps each behaviour's best, so no rival is beaten by a poor version of it. Steering uses
only arithmetic on the heading's sine and cosine (agents/portable.py).
"""

from __future__ import annotations

import math

from tartarus_py.agents.portable import sincos
from tartarus_py.scenarios.arena import Arena
from tartarus_py.scenarios.body import CS_PUCK, Reading

__all__ = ["GENTLE", "ORBIT", "POLICIES", "Policy"]

ORBIT = 0.3  # m: the radius at which policies that stay near the light circle it
GENTLE = 0.45  # the sharpest turn (v_rot) that keeps a carried puck (the slip rule: 0.5)
AVOID_CM = 40.0  # ultrasonic reading below which a cruiser turns away from a wall
_AHEAD_S, _AHEAD_C = sincos(0.6)  # a point 0.6 rad ahead on the orbit, to pursue


def _clamp(v: float) -> float:
    return -1.0 if v < -1.0 else 1.0 if v > 1.0 else v


class Policy:
    """A scripted policy: `reset(arena)` at the start of an episode, then `act(arena,
    reading)` -> (left, right) each control step. It may read the arena's ground truth.
    `variants` are the parameter settings tried; the audit keeps each behaviour's best, so a
    rival is never beaten by a poor version of it."""

    name = ""
    variants: tuple[dict[str, float], ...] = ({},)

    def __init__(self, **params: float) -> None:
        self.params = params

    def reset(self, arena: Arena) -> None:
        pass

    def act(self, arena: Arena, reading: Reading) -> tuple[float, float]:
        raise NotImplementedError

    # --- steering from the ground truth ---------------------------------------------------

    @staticmethod
    def steer(arena: Arena, tx: float, ty: float, speed: float, sharpest: float) -> tuple:
        """Wheel commands that head for (tx, ty): turn in place if it lies behind, else turn
        toward it by at most `sharpest` (v_rot) while driving at `speed`."""
        sh, ch = arena.heading(0)
        dx, dy = tx - arena.x[0], ty - arena.y[0]
        d = math.sqrt(dx * dx + dy * dy) or 1e-9
        cross = (ch * dy - sh * dx) / d  # sin of the target's bearing, left positive
        dot = (ch * dx + sh * dy) / d
        if dot < 0.0 and sharpest >= 1.0:
            return (-1.0, 1.0) if cross >= 0.0 else (1.0, -1.0)
        turn = max(-sharpest, min(sharpest, 2.0 * cross if dot > 0.0 else math.copysign(1, cross)))
        v = min(speed, 1.0 - abs(turn))
        return _clamp(v - turn), _clamp(v + turn)

    @staticmethod
    def orbit_point(arena: Arena, orbit: float) -> tuple[float, float]:
        """The point 0.6 rad ahead (counter-clockwise) on the circle of radius `orbit` round
        the light: pursuing it circles the light."""
        h = arena.cfg.size / 2
        ux, uy = arena.x[0] - h, arena.y[0] - h
        d = math.sqrt(ux * ux + uy * uy) or 1e-9
        ux, uy = ux / d, uy / d
        return (
            h + orbit * (ux * _AHEAD_C - uy * _AHEAD_S),
            h + orbit * (ux * _AHEAD_S + uy * _AHEAD_C),
        )

    @staticmethod
    def light_distance(arena: Arena) -> float:
        return arena.light_distance(0)

    def to_light(self, arena: Arena, sharpest: float) -> tuple[float, float]:
        """Head for the light, then circle it at `orbit` metres, turning at most `sharpest`."""
        orbit = self.params.get("orbit", ORBIT)
        if self.light_distance(arena) > orbit + 0.1:
            h = arena.cfg.size / 2
            return self.steer(arena, h, h, 1.0, sharpest)
        return self.steer(arena, *self.orbit_point(arena, orbit), 1.0, sharpest)


class Still(Policy):
    name = "still"

    def act(self, arena, reading):
        return 0.0, 0.0


class Spin(Policy):
    name = "spin"

    def act(self, arena, reading):
        return -1.0, 1.0


class Cruise(Policy):
    """Straight ahead at full speed; below `avoid` cm turn in place until the way ahead is
    `clear` cm free (a long clear way makes long straight runs, which f_obs pays for)."""

    name = "cruise"
    variants = (
        {"avoid": 40, "clear": 60},
        {"avoid": 60, "clear": 150},
        {"avoid": 80, "clear": 130},
    )

    def reset(self, arena):
        self.turning = False

    def act(self, arena, reading):
        avoid, clear = self.params.get("avoid", AVOID_CM), self.params.get("clear", 60.0)
        if reading.us < avoid or (self.turning and reading.us < clear):
            self.turning = True
            return 1.0, -1.0
        self.turning = False
        return 1.0, 1.0


class Shuttle(Policy):
    """Back and forth along a line at full speed, never turning: forward until the wall ahead
    is `near` cm away, backward until it is `far` (v_trans pays for speed either way); with
    `through`, the line first turned to cross the light."""

    name = "shuttle"
    variants = (
        {"near": 40, "far": 180, "through": 0},
        {"near": 40, "far": 180, "through": 1},
        {"near": 20, "far": 150, "through": 1},
    )

    def reset(self, arena):
        self.back = False
        self.aligned = not self.params["through"]

    def act(self, arena, reading):
        if not self.aligned:
            h = arena.cfg.size / 2
            sh, ch = arena.heading(0)
            dx, dy = h - arena.x[0], h - arena.y[0]
            if ch * dx + sh * dy > 0.995 * math.sqrt(dx * dx + dy * dy):
                self.aligned = True
            else:
                return -1.0, 1.0
        if self.back and reading.us >= self.params["far"]:
            self.back = False
        elif not self.back and reading.us <= self.params["near"]:
            self.back = True
        return (-1.0, -1.0) if self.back else (1.0, 1.0)


class Phototaxis(Policy):
    """Head for the light at full speed, then circle it at `orbit` metres, moving."""

    name = "phototaxis"
    variants = ({"orbit": 0.2}, {"orbit": 0.3}, {"orbit": 0.45})

    def act(self, arena, reading):
        return self.to_light(arena, 1.0)


class PhototaxisStop(Policy):
    """Head for the light, and stop once within ORBIT metres of it."""

    name = "phototaxis-stop"
    variants = ({"orbit": 0.15}, {"orbit": 0.3})

    def act(self, arena, reading):
        if self.light_distance(arena) <= self.params.get("orbit", ORBIT):
            return 0.0, 0.0
        h = arena.cfg.size / 2
        return self.steer(arena, h, h, 1.0, 1.0)


class Braitenberg(Policy):
    """From the sensors alone: turn toward the brighter light sensor, away from a near wall."""

    name = "braitenberg"
    variants = ({"gain": 3.0, "base": 0.7}, {"gain": 10.0, "base": 1.0})

    def act(self, arena, reading):
        if reading.us < AVOID_CM:
            return 1.0, -1.0
        k = self.params["gain"] * (reading.ls_left - reading.ls_right) / 100.0
        base = self.params["base"]
        return _clamp(base - k), _clamp(base + k)


class _Pucks(Policy):
    """Shared by the policies that fetch a puck: the nearest one not near the light yet."""

    def target_puck(self, arena: Arena) -> int | None:
        h = arena.cfg.size / 2
        best, best_d = None, math.inf
        for p, (px, py) in enumerate(zip(arena.px, arena.py, strict=True)):
            if arena.held_by[p] >= 0 or math.hypot(px - h, py - h) < arena.cfg.near_light:
                continue
            d = math.hypot(px - arena.x[0], py - arena.y[0])
            if d < best_d:
                best, best_d = p, d
        return best

    def fetch(self, arena: Arena) -> tuple[float, float]:
        p = self.target_puck(arena)
        if p is None:  # every puck is near the light already
            return self.to_light(arena, 1.0)
        near = math.hypot(arena.px[p] - arena.x[0], arena.py[p] - arena.y[0]) < 0.3
        # close to the puck, turn gently: a sharp turn grips nothing (the slip rule)
        return self.steer(arena, arena.px[p], arena.py[p], 0.6, GENTLE if near else 1.0)


class Carry(_Pucks):
    """Fetch a puck, carry it to the light in gentle turns, circle the light holding it."""

    name = "carry"
    variants = ({"orbit": 0.2}, {"orbit": 0.3}, {"orbit": 0.45})

    def act(self, arena, reading):
        if arena.holding[0] < 0:
            return self.fetch(arena)
        return self.to_light(arena, GENTLE)


class HoldCruise(_Pucks):
    """Fetch a puck, then cruise with it wherever, turning gently below `avoid` cm to keep it."""

    name = "hold-cruise"
    # (a wider berth makes it circle the middle of the arena, which is carrying to the light)
    variants = ({"avoid": 60}, {"avoid": 90})

    def act(self, arena, reading):
        if arena.holding[0] < 0:
            return self.fetch(arena)
        if reading.us < self.params["avoid"]:
            return _clamp(0.55 + GENTLE), _clamp(0.55 - GENTLE)
        return 1.0, 1.0


class Repel(Policy):
    """The cruiser, backing off any puck that gets into the gripper (backing up releases it)
    and turning away from it."""

    name = "repel"
    variants = Cruise.variants

    def reset(self, arena):
        self.back = 0
        self.cruise = Cruise(**self.params)
        self.cruise.reset(arena)

    def act(self, arena, reading):
        if reading.cs == CS_PUCK and not self.back:
            self.back = 6
        if self.back:
            self.back -= 1
            return (-1.0, -1.0) if self.back >= 4 else (1.0, -1.0)
        return self.cruise.act(arena, reading)


POLICIES: dict[str, type[Policy]] = {
    p.name: p
    for p in (
        Still,
        Spin,
        Cruise,
        Shuttle,
        Phototaxis,
        PhototaxisStop,
        Braitenberg,
        Carry,
        HoldCruise,
        Repel,
    )
}
