"""Feed-forward tanh networks with biases, weights as one flat vector (docs/architecture.md,
"Learners")."""

from __future__ import annotations

import numpy as np

__all__ = ["forward", "n_weights"]


def n_weights(sizes: tuple[int, ...]) -> int:
    """Number of genes of a network with these layer sizes: 2-3-1 has 13, 4-5-2 has 37."""
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=False))


def forward(weights: np.ndarray, x: np.ndarray, sizes: tuple[int, ...]) -> np.ndarray:
    """Outputs in [-1, 1] for a batch of inputs `x` (rows); per layer W (in×out) then b (out)."""
    off = 0
    for a, b in zip(sizes[:-1], sizes[1:], strict=False):
        w = weights[off : off + a * b].reshape(a, b)
        off += a * b
        x = np.tanh(x @ w + weights[off : off + b])
        off += b
    return x
