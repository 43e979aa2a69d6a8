import numpy as np
from harness import solved_weights

from tartarus_py.scenarios.orgate import MAX_FITNESS, N_WEIGHTS, OrGate


def test_fitness_is_four_minus_squared_error():
    task = OrGate()
    w = np.zeros(N_WEIGHTS)  # every output is 0.5
    fitness, solved = task.evaluate(w)
    assert np.isclose(fitness, MAX_FITNESS - 4 * 0.25) and not solved


def test_tolerance_decides_solved():
    w = solved_weights()
    out = OrGate().outputs(w)
    worst = np.abs(out - [0, 1, 1, 1]).max()
    assert OrGate(0.1).evaluate(w)[1]
    assert not OrGate(worst * 0.99).evaluate(w)[1]
