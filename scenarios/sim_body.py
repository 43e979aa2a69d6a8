"""A simulated robot behind the body contract (scenarios/body.py): one robot of an arena."""

from __future__ import annotations

from tartarus_py.scenarios.arena import Arena
from tartarus_py.scenarios.body import Reading

__all__ = ["SimBody"]


class SimBody:
    """Robot `index` of an arena behind the body contract. With one robot per arena (the
    default) `step` advances the whole world; robots sharing an arena are stepped together
    by `Arena.step`."""

    def __init__(self, arena: Arena | None = None, index: int = 0) -> None:
        self.arena = arena if arena is not None else Arena()
        if not 0 <= index < self.arena.k:
            raise ValueError(f"robot {index} is not in an arena of {self.arena.k}")
        self.index = index
        self.pose: tuple[float, float, float] | None = None  # placement for reset, if fixed

    def reset(self, seed: int | None = None) -> Reading:
        a = self.arena
        a.reset(seed, None if self.pose is None else [self.pose])
        return a.read(self.index)

    def step(self, left: float, right: float) -> Reading:
        a = self.arena
        if a.k == 1:
            a.step(((left, right),))
        else:
            raise RuntimeError("robots sharing an arena are stepped by Arena.step")
        return a.read(self.index)

    def stop(self) -> None:
        self.arena.v[self.index] = (0.0, 0.0)

    def close(self) -> None:
        self.stop()

    def __enter__(self) -> SimBody:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
