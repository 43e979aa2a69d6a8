"""A point robot in an empty 2 m square with a light at its centre: a body for the learning
robots. A body plugin is a function (local, arena) -> body, where `local` holds the robot's
local settings and `arena` tartarus' ArenaConfig of the run; the body keeps the contract of
tartarus' scenarios/body.py (reset, step, stop, close, a context manager).
"""

import math

import numpy as np

from tartarus_py.scenarios.body import CS_DEFAULT, Reading, check_commands


class PointRobot:
    def __init__(self):
        self.x = self.y = 1.0
        self.heading = 0.0

    def reset(self, seed=None):
        rng = np.random.default_rng(seed)
        self.x, self.y = rng.uniform(0.2, 1.8, 2)
        self.heading = rng.uniform(-math.pi, math.pi)
        return self._read(0.0, 0.0)

    def step(self, left, right):
        check_commands(left, right)
        self.heading += 0.5 * (right - left)
        self.x = min(1.95, max(0.05, self.x + 0.03 * (left + right) * math.cos(self.heading)))
        self.y = min(1.95, max(0.05, self.y + 0.03 * (left + right) * math.sin(self.heading)))
        return self._read(left, right)

    def _read(self, left, right):
        light = 100.0 / (1.0 + (math.hypot(self.x - 1.0, self.y - 1.0) / 0.8) ** 2)
        wall = min(self.x, self.y, 2.0 - self.x, 2.0 - self.y)
        return Reading(min(200.0, 100.0 * wall), light, light, CS_DEFAULT, left, right)

    def stop(self):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def point_robot(local, arena):
    return PointRobot()
