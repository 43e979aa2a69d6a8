from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.results.metrics import convergence, needed


def test_needed_is_ceil_of_the_share():
    assert needed(20) == 18 and needed(40) == 36 and needed(81) == 73 and needed(1) == 1


def test_eta_from_a_curve():
    curve = [[0.0, 0], [3.5, 1], [4.0, 2], [9.25, 9], [10.0, 8]]
    assert convergence(curve, 10) == {"t_first": 3.5, "t90": 9.25, "eta": 5.75, "censored": False}


def test_censored_runs_have_no_eta():
    assert convergence([[0.0, 0], [2.0, 3]], 10) == {
        "t_first": 2.0,
        "t90": None,
        "eta": None,
        "censored": True,
    }
    assert convergence([[0.0, 0]], 10)["t_first"] is None


@given(st.lists(st.tuples(st.floats(0, 100), st.integers(0, 20)), max_size=30), st.integers(1, 20))
def test_t_first_never_after_t90(points, n):
    curve = [[t, min(c, n)] for t, c in sorted(points)]
    m = convergence(curve, n)
    if not m["censored"]:
        assert m["t_first"] <= m["t90"] and m["eta"] >= 0
