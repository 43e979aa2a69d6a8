"""One evaluation of a robot controller, shared by both robot learners (docs/immune.md).

A controller is a 4-5-2 tanh network over the epitope (the four sensors normalised); an
evaluation runs `recovery` unscored control steps, then up to τ scored ones, and its fitness is
the mean step reward times τ. Each controller is evolved by its own (1+1)-online ES.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tartarus_py.agents.es import OnlineES
from tartarus_py.agents.portable import tanh

__all__ = ["N_WEIGHTS", "SIZES", "Controller", "Evaluation", "new_es"]

SIZES = (4, 5, 2)  # inputs: LS left, LS right, US, CS (normalised); outputs: left, right motors
N_WEIGHTS = sum((a + 1) * b for a, b in zip(SIZES[:-1], SIZES[1:], strict=False))


class Controller:
    """A 4-5-2 tanh network with its weights unpacked once (it runs every control step).

    Plain floats in a fixed order with agents/portable.py's tanh: a BLAS kernel or numpy's
    SIMD tanh would give other last bits on other machines (docs/interpretations.md, "Seeds
    and reproducibility"), and at this size Python arithmetic is faster than numpy's calls.
    """

    __slots__ = ("weights", "_w")

    def __init__(self, weights: np.ndarray) -> None:
        self.weights = weights
        self._w = [float(v) for v in weights]

    def __call__(self, x: tuple[float, float, float, float]) -> tuple[float, float]:
        x0, x1, x2, x3 = x
        w = self._w
        # layer 1: W is 4 x 5 row-major (weights[0:20]), then the biases (weights[20:25])
        h0 = tanh(x0 * w[0] + x1 * w[5] + x2 * w[10] + x3 * w[15] + w[20])
        h1 = tanh(x0 * w[1] + x1 * w[6] + x2 * w[11] + x3 * w[16] + w[21])
        h2 = tanh(x0 * w[2] + x1 * w[7] + x2 * w[12] + x3 * w[17] + w[22])
        h3 = tanh(x0 * w[3] + x1 * w[8] + x2 * w[13] + x3 * w[18] + w[23])
        h4 = tanh(x0 * w[4] + x1 * w[9] + x2 * w[14] + x3 * w[19] + w[24])
        # layer 2: W is 5 x 2 (weights[25:35]), then the biases (weights[35:37])
        return (
            tanh(h0 * w[25] + h1 * w[27] + h2 * w[29] + h3 * w[31] + h4 * w[33] + w[35]),
            tanh(h0 * w[26] + h1 * w[28] + h2 * w[30] + h3 * w[32] + h4 * w[34] + w[36]),
        )


def new_es(weights: np.ndarray, p: dict[str, Any]) -> OnlineES:
    return OnlineES(
        weights,
        -math.inf,
        False,
        p["sigma0"],
        p["sigma_min"],
        p["sigma_max"],
        p["weight_bound"],
        blend=p["reeval"] == "blend",
    )


class Evaluation:
    """Shared by both learners: their ES and evaluation parameters; recovery steps, then up
    to τ scored steps."""

    def _setup(
        self,
        rng: np.random.Generator,
        *,
        tau: int,
        recovery: int,
        min_steps: int,
        p_reeval: float,
        reeval: str,
        sigma0: float,
        sigma_min: float,
        sigma_max: float,
        weight_bound: float,
        init_range: float,
        robot: int,
        evolution: str = "on",
    ) -> None:
        self.rng = rng
        self.tau, self.recovery, self.min_steps = tau, recovery, min_steps
        self.p_reeval = p_reeval
        self.init_range = init_range
        self.robot = robot
        self.evolve = evolution == "on"  # 'off': a negative control, no mutation ever
        self.es_params = {
            "sigma0": sigma0,
            "sigma_min": sigma_min,
            "sigma_max": sigma_max,
            "weight_bound": weight_bound,
            "reeval": reeval,
        }
        self.iteration = 0  # iterations completed
        self.evaluations = 0
        self.phase = "idle"
        self.log: list[dict[str, Any]] = []
        self.received = 0  # foreign antibodies that reached XRep
        self.sources: set[int] = set()  # robots they came from

    def _begin(self, es: OnlineES) -> None:
        """Start an evaluation of `es`: its champion if never evaluated, a re-evaluation of
        it with probability p_reeval, else a mutant (never with evolution off)."""
        self.es_now = es
        if es.fitness == -math.inf:
            self.kind = "first"
            self._start_eval(es.champion)
        elif not self.evolve or self.rng.random() < self.p_reeval:
            self.kind = "reeval"
            self._start_eval(es.champion)
        else:
            self.kind = "mutant"
            self._start_eval(es.mutant(self.rng))

    def _tell(self, fitness: float) -> None:
        """Give the ES the evaluation's result."""
        es = self.es_now
        if self.kind == "first":
            es.fitness = fitness
        elif self.kind == "reeval":
            es.reevaluated(fitness)
        else:
            es.tell(self.ctl.weights, fitness, False, mutant=True)

    def _start_eval(self, weights: np.ndarray) -> None:
        self.ctl = Controller(weights)
        self.phase = "recovery"
        self.left = self.recovery
        self.total = self.total_recovery = 0.0
        self.n = 0

    def _score(self, reward: float) -> bool:
        """Count one step; True when the evaluation has run its τ scored steps."""
        if self.phase == "recovery":
            self.total_recovery += reward
            self.left -= 1
            if self.left <= 0:
                self.phase = "eval"
            return False
        self.total += reward
        self.n += 1
        return self.n >= self.tau

    def _fitness(self) -> float:
        # An evaluation cut short counts its mean step reward over τ steps
        # (docs/interpretations.md, "Immune learner").
        # A Python float whatever the body's numbers are (numpy's do not go on the wire).
        return float(self.total / self.n * self.tau) if self.n else 0.0
