"""The OR-gate task of the sharing experiments: a 2-3-1 tanh network learns OR
(docs/architecture.md, "Experiments"; docs/interpretations.md, "Learning")."""

from __future__ import annotations

import numpy as np

from tartarus_py.agents.ann import forward, n_weights
from tartarus_py.agents.portable import tanh

__all__ = ["MAX_FITNESS", "SIZES", "OrGate"]

SIZES = (2, 3, 1)
N_WEIGHTS = n_weights(SIZES)
MAX_FITNESS = 4.0
_X = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])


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
        # forward() for the four 0/1 patterns, written out: a multiplication by 1 or 0 and
        # an addition of 0 are exact, so this is the same arithmetic in the same order.
        w = weights.tolist()
        a0, a1, a2, c0, c1, c2, b0, b1, b2, v0, v1, v2, bo = w
        ys = []
        for h0, h1, h2 in (
            (tanh(b0), tanh(b1), tanh(b2)),  # (0, 0)
            (tanh(c0 + b0), tanh(c1 + b1), tanh(c2 + b2)),  # (0, 1)
            (tanh(a0 + b0), tanh(a1 + b1), tanh(a2 + b2)),  # (1, 0)
            (tanh(a0 + c0 + b0), tanh(a1 + c1 + b1), tanh(a2 + c2 + b2)),  # (1, 1)
        ):
            ys.append((tanh(h0 * v0 + h1 * v1 + h2 * v2 + bo) + 1.0) * 0.5)
        err = [ys[0], ys[1] - 1.0, ys[2] - 1.0, ys[3] - 1.0]  # targets 0, 1, 1, 1
        sq = err[0] * err[0] + err[1] * err[1] + err[2] * err[2] + err[3] * err[3]
        return MAX_FITNESS - sq, max(abs(e) for e in err) < self.tolerance
