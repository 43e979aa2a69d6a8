import numpy as np

from tartarus_py.agents.ann import forward, n_weights


def test_weight_counts_of_the_papers_networks():
    assert n_weights((2, 3, 1)) == 13
    assert n_weights((4, 5, 2)) == 37


def test_forward_layout_is_weights_then_biases_per_layer():
    sizes = (2, 1)
    w = np.array([0.5, -0.25, 0.1])  # W (2x1) then b (1)
    x = np.array([[1.0, 2.0]])
    assert np.allclose(forward(w, x, sizes), np.tanh(1.0 * 0.5 + 2.0 * -0.25 + 0.1))
    y = forward(np.zeros(37), np.ones((5, 4)), (4, 5, 2))
    assert y.shape == (5, 2) and np.all(y == 0)
