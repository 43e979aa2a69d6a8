"""The body contract (docs/architecture.md, "Bodies"): what a learner drives, simulated or real.

A body is as plain as a Gymnasium environment: `reset(seed)` gives the first reading,
`step(left, right)` applies motor commands in [-1, 1] for one control period and returns the
raw sensors after it, `stop()` stops the motors, `close()` releases the body. It is a context
manager that stops the motors on the way out, whatever happened. What a body may offer beyond
that is a named Protocol (`ReportsHealth`; `InArena`, a simulated body's world), found
through a `Wrapper` (a body around a body, as Gymnasium's) by `arena_of`; `check_body` checks
the contract as Gymnasium's `check_env` checks an environment's.
"""

from __future__ import annotations

import math
import time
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
    "InArena",
    "Reading",
    "ReportsHealth",
    "Wrapper",
    "arena_of",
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


@runtime_checkable
class InArena(Protocol):
    """A simulated body: robot `index` of `arena` (scenarios/arena.py), put at `pose` by
    `reset` when one is set. The arena is what a real robot lacks: a lamp the run switches,
    the ground truth a test phase measures and a trace records."""

    arena: Any
    index: int
    pose: tuple[float, float, float] | None


class Wrapper:
    """A body around a body (as Gymnasium's `Wrapper`): the contract forwarded, a method
    overridden where the wrapper changes it (a control period in wall-clock time, say);
    `unwrapped` is the body inside every wrapper."""

    def __init__(self, body: Any) -> None:
        self.body = body

    @property
    def unwrapped(self) -> Any:
        inner = self.body
        while isinstance(inner, Wrapper):
            inner = inner.body
        return inner

    def reset(self, seed: int | None = None) -> Reading:
        return self.body.reset(seed)

    def step(self, left: float, right: float) -> Reading:
        return self.body.step(left, right)

    def stop(self) -> None:
        self.body.stop()

    def close(self) -> None:
        self.body.close()

    def __enter__(self) -> Any:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def arena_of(body: Any) -> InArena | None:
    """The simulated body under `body` (through its wrappers), or None for a real robot."""
    inner = body.unwrapped if isinstance(body, Wrapper) else body
    return inner if isinstance(inner, InArena) else None


def check_commands(left: float, right: float) -> None:
    """Motor commands must be finite numbers in [-1, 1]."""
    for v in (left, right):
        if not (math.isfinite(v) and -1.0 <= v <= 1.0):
            raise ValueError(f"motor command {v!r} is outside [-1, 1]")


def _reading(r: Any, where: str) -> Reading:
    assert isinstance(r, Reading), f"{where} returned {type(r).__name__}, not Reading"
    for name in ("us", "ls_left", "ls_right", "speed_left", "speed_right"):
        v = getattr(r, name)
        assert isinstance(v, (int, float)) and not isinstance(v, bool), (
            f"{where}: {name} is {type(v).__name__}, not a number"
        )
    assert isinstance(r.cs, (int, np.integer)) and not isinstance(r.cs, bool), (
        f"{where}: cs is {type(r.cs).__name__}, not an integer"
    )
    try:
        r.check()
    except ValueError as exc:
        raise AssertionError(f"{where}: {exc}") from None
    return r


def check_body(
    body: Body, steps: int = 20, seed: int = 0, *, seeded: bool = True, hold: float = 0.25
) -> None:
    """Check that `body` keeps the contract; raises AssertionError saying what it broke.

    Every implementation (the arena, an NXT over nxt-python, a plugin) must pass it: readings
    of the right types within the sensors' scales from `reset` and `step`; commands outside
    [-1, 1], NaN or not numbers refused; `stop()` (twice) leaves the wheels still; the body a
    context manager that returns itself and lets an exception through. With `seeded` (a
    simulated body; a real robot cannot be put back) the same seed gives the same first
    reading. The full command is held `hold` seconds before `stop()`, as a robot waiting for
    its swarm holds it: the reading after the stop must not count the wheels' turning before it.
    """
    first = _reading(body.reset(seed), "reset()")
    if seeded:
        again = _reading(body.reset(seed), "reset()")
        assert again == first, f"reset({seed}) twice gave {first} and then {again}"
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        left, right = (float(v) for v in rng.uniform(-1, 1, 2))
        _reading(body.step(left, right), f"step({left:.3f}, {right:.3f})")
    for bad in (1.5, -1.01, math.nan, math.inf):
        try:
            body.step(bad, 0.0)
        except ValueError:
            pass
        else:
            raise AssertionError(f"step({bad}, 0) was accepted: commands must be in [-1, 1]")
    try:
        body.step("fast", 0.0)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        pass
    else:
        raise AssertionError("step('fast', 0) was accepted: commands are numbers")
    _reading(body.step(1.0, 1.0), "step(1, 1)")
    time.sleep(hold)
    assert body.stop() is None, "stop() returns nothing"
    body.stop()  # twice: stopping a stopped robot is no error
    still = _reading(body.step(0.0, 0.0), "step(0, 0) after stop()")
    assert abs(still.speed_left) <= 0.05 and abs(still.speed_right) <= 0.05, (
        f"the wheels still turn after stop() and step(0, 0): {still}"
    )

    class _Probe(Exception):
        pass

    with body as b:
        assert b is body, "__enter__ must return the body"
    try:
        with body:
            raise _Probe
    except _Probe:
        pass
    else:
        raise AssertionError("__exit__ swallowed an exception: it must let it through")
