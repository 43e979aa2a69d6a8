"""Feed-forward tanh networks with biases, weights as one flat vector (docs/architecture.md,
"Learners").

Plain floats summed in a fixed order with agents/portable.py's tanh, never a BLAS kernel or a
SIMD ufunc, so a network gives the same bits on every machine (docs/interpretations.md,
"Seeds and reproducibility").
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tartarus_py.agents.portable import tanh

__all__ = ["forward", "n_weights", "squared_error"]


def n_weights(sizes: tuple[int, ...]) -> int:
    """Number of genes of a network with these layer sizes: 2-3-1 has 13, 4-5-2 has 37."""
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=False))


def forward(weights: Sequence[float], x: Sequence[Sequence[float]], sizes: tuple[int, ...]):
    """Outputs in [-1, 1] for a batch of inputs `x` (rows), as an array of rows; per layer
    W (in×out, row-major) then b (out). Unit j of a layer is tanh(Σ_i x_i W_ij + b_j), the
    sum taken over i in order, then the bias added."""
    w = [float(v) for v in weights]
    out = []
    for row in x:
        a = [float(v) for v in row]
        off = 0
        for n_in, n_out in zip(sizes[:-1], sizes[1:], strict=False):
            nxt = []
            for j in range(n_out):
                s = a[0] * w[off + j]
                for i in range(1, n_in):
                    s = s + a[i] * w[off + i * n_out + j]
                nxt.append(tanh(s + w[off + n_in * n_out + j]))
            off += (n_in + 1) * n_out
            a = nxt
        out.append(a)
    return np.array(out)


def squared_error(y: Sequence[float], t: Sequence[float]) -> float:
    """Σ (y − t)², summed in order (a BLAS dot product sums in its kernel's order)."""
    s = 0.0
    for a, b in zip(y, t, strict=True):
        e = float(a) - float(b)
        s = s + e * e
    return s
