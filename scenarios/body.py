"""The body contract (docs/architecture.md, "Bodies"): what a learner drives, simulated or real.

A body is as plain as a Gymnasium environment: `reset(seed)` gives the first reading,
`step(left, right)` applies motor commands in [-1, 1] for one control period and returns the
raw sensors after it, `stop()` stops the motors, `close()` releases the body. It is a context
manager that stops the motors on the way out, whatever happened.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "US_MAX",
    "LS_MAX",
    "CS_MAX",
    "CS_DEFAULT",
    "CS_PUCK",
    "Body",
    "Reading",
    "ReportsHealth",
    "check_body",
]

US_MAX = 200.0  # ultrasonic, cm (high = far)
LS_MAX = 100.0  # light sensors (high = near the light)
CS_MAX = 9  # colour sensor scale 0..9
CS_DEFAULT = 7  # nothing in the gripper
CS_PUCK = 3  # a yellow puck in the gripper


@dataclass(frozen=True, slots=True)
class Reading:
    """Raw sensors on the paper's scales: ultrasonic 0–200, light 0–100 each, colour 0–9, and
    the wheels' measured speeds over the last step (−1..1 of the 70 % cap; an NXT's motor
    tachometers give them). The reward's v_trans and v_rot use the measured speeds: with the
    commanded ones, a robot pressing against a wall would be paid for moving."""

    us: float
    ls_left: float
    ls_right: float
    cs: int
    speed_left: float = 0.0
    speed_right: float = 0.0

    def check(self) -> None:
        """Raise ValueError for a reading outside the scales (a faulty sensor or driver)."""
        for name, v, hi in (
            ("us", self.us, US_MAX),
            ("ls_left", self.ls_left, LS_MAX),
            ("ls_right", self.ls_right, LS_MAX),
            ("cs", self.cs, CS_MAX),
        ):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= hi):
                raise ValueError(f"sensor {name} read {v!r}, outside 0..{hi:g}")
        for name, v in (("speed_left", self.speed_left), ("speed_right", self.speed_right)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and -1.0 <= v <= 1.0):
                raise ValueError(f"wheel {name} read {v!r}, outside -1..1")


class Body(Protocol):
    def reset(self, seed: int | None = None) -> Reading: ...
    def step(self, left: float, right: float) -> Reading: ...
    def stop(self) -> None: ...
    def close(self) -> None: ...
    def __enter__(self) -> Any: ...
    def __exit__(self, *exc: object) -> None: ...


@runtime_checkable
class ReportsHealth(Protocol):
    """A body that can say how it is (a real brick: battery, faults, watchdog stops,
    firmware); the robot's record carries it (`health`)."""

    def health(self) -> dict[str, Any]: ...


def check_commands(left: float, right: float) -> None:
    """Motor commands must be finite numbers in [-1, 1]."""
    for v in (left, right):
        if not (math.isfinite(v) and -1.0 <= v <= 1.0):
            raise ValueError(f"motor command {v!r} is outside [-1, 1]")


def check_body(body: Body, steps: int = 20, seed: int = 0) -> None:
    """Check that `body` keeps the contract; raises AssertionError saying what it broke.

    Any implementation (the arena, an NXT over nxt-python) must pass it.
    """
    first = body.reset(seed)
    assert isinstance(first, Reading), f"reset() returned {type(first).__name__}, not Reading"
    first.check()
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        left, right = (float(v) for v in rng.uniform(-1, 1, 2))
        r = body.step(left, right)
        assert isinstance(r, Reading), f"step() returned {type(r).__name__}, not Reading"
        r.check()
    for bad in (1.5, -1.01, math.nan):
        try:
            body.step(bad, 0.0)
        except ValueError:
            pass
        else:
            raise AssertionError(f"step({bad}, 0) was accepted: commands must be in [-1, 1]")
    body.stop()
    with body as b:
        assert b is body, "__enter__ must return the body"
