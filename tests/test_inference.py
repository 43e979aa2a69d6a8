"""The study's statistics (analysis/inference.py): effects, one-sided tests, bootstrap CIs."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.analysis import inference

values = st.lists(st.floats(-100, 100, allow_nan=False), min_size=3, max_size=25)


@settings(max_examples=40, deadline=None)
@given(values, st.floats(-5, 5, allow_nan=False))
def test_a_paired_effect_is_the_mean_difference_and_lies_in_its_ci(b, shift):
    a = [x + shift for x in b]
    o = inference.paired(a, b, "greater", boot=200, seed=1)
    assert abs(o.effect - shift) < 1e-6
    assert o.ci_low - 1e-6 <= o.effect <= o.ci_high + 1e-6
    assert o.runs == len(b)


@settings(max_examples=40, deadline=None)
@given(values)
def test_the_one_sided_tests_point_both_ways(b):
    a = [x + 10.0 for x in b]
    assert (
        inference.paired(a, b, "greater", boot=100).p < inference.paired(a, b, "less", boot=100).p
    )
    u_greater = inference.unpaired(a, b, "greater", boot=100).p
    assert u_greater <= inference.unpaired(a, b, "less", boot=100).p


def test_identical_runs_give_no_evidence():
    o = inference.paired([1.0] * 10, [1.0] * 10, "greater", boot=100)
    assert o.p == 1.0 and o.effect == 0.0


def test_the_bootstrap_is_reproducible_from_its_seed():
    rng = np.random.default_rng(3)
    a, b = rng.normal(1, 1, 15), rng.normal(0, 1, 15)
    one = inference.unpaired(a, b, "greater", boot=300, seed=9)
    assert one == inference.unpaired(a, b, "greater", boot=300, seed=9)
    assert one != inference.unpaired(a, b, "greater", boot=300, seed=10)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=40))
def test_a_rate_lies_in_its_exact_interval(hits):
    o = inference.rate(hits)
    assert o.ci_low <= o.effect <= o.ci_high and o.p is None
    assert o.effect == sum(hits) / len(hits)


def test_an_existence_rate_beats_a_control_only_when_it_is_higher():
    assert inference.versus_control([True] * 20, [False] * 20).p < 1e-6
    assert inference.versus_control([True] * 20, [True] * 20).p == 1.0


def test_a_trend_is_kendalls_tau():
    xs = [5] * 6 + [10] * 6 + [20] * 6
    falling = [30 - x + 0.1 * i for i, x in enumerate(xs)]
    o = inference.trend(xs, falling, "less", boot=200)
    assert o.effect < -0.5 and o.p < 0.01
    assert inference.trend(xs, falling, "greater", boot=200).p > 0.5
    assert inference.trend([1, 1, 1], [1, 2, 3], "less").p is None  # one level: no trend
