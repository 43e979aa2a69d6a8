"""The XOR task on the OR gate's 2-3-1 network: harder than OR, a solution is rarer.

A task is made from the run's parameters (`params`: tartarus' RunParams) and has
`evaluate(weights) -> (fitness, solved)`, `n_weights` and `max_fitness`.
"""

import numpy as np

from tartarus_py.agents.ann import forward, squared_error


class XorGate:
    n_weights = 13
    max_fitness = 4.0
    inputs = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]])
    targets = np.array([0.0, 1.0, 1.0, 0.0])

    def __init__(self, params):
        self.tolerance = params.tolerance

    def evaluate(self, weights):
        # forward() and squared_error() sum in a fixed order: the same bits on every machine
        y = (forward(weights, self.inputs, (2, 3, 1))[:, 0] + 1.0) / 2.0
        err = y - self.targets
        sq = squared_error(y, self.targets)
        return self.max_fitness - sq, bool(np.abs(err).max() < self.tolerance)
