"""The OR-gate task of the sharing experiments: a 2-3-1 tanh network learns OR
(docs/architecture.md, "Experiments"; docs/interpretations.md, "Learning")."""

from __future__ import annotations

import numpy as np

from tartarus_py.agents.ann import forward, n_weights

__all__ = ["MAX_FITNESS", "SIZES", "OrGate"]

SIZES = (2, 3, 1)
N_WEIGHTS = n_weights(SIZES)
MAX_FITNESS = 4.0
_X = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
_T = np.array([0.0, 1.0, 1.0, 1.0])


class OrGate:
    """Fitness = 4 − Σ(y − t)² over the four patterns, y = (tanh output + 1)/2 in [0, 1].

    Solved when every |y − t| < tolerance (0.1 by default). Nodes do solve it alone: without
    sharing, 90 % of 40 nodes hold a solution after about 250 iterations, against 47 with
    sharing (docs/study.md, "Results"), so sharing is what makes convergence fast.
    """

    n_weights = N_WEIGHTS
    max_fitness = MAX_FITNESS

    def __init__(self, tolerance: float = 0.1) -> None:
        self.tolerance = tolerance

    def outputs(self, weights: np.ndarray) -> np.ndarray:
        return (forward(weights, _X, SIZES)[:, 0] + 1.0) * 0.5

    def evaluate(self, weights: np.ndarray) -> tuple[float, bool]:
        err = self.outputs(weights) - _T
        return MAX_FITNESS - float(err @ err), bool(np.abs(err).max() < self.tolerance)
