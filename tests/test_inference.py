"""The study's statistics (analysis/inference.py): effects, one-sided tests, bootstrap CIs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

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


ranks = st.lists(st.integers(0, 4).map(float), min_size=2, max_size=30)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(ranks, ranks), min_size=1, max_size=6))
def test_the_resampled_tau_is_scipys_to_the_bit(pairs):
    # a trend's CI takes τ over thousands of resamples at once; ties (the factor's few levels),
    # all-tied rows (scipy's nan) and sizes 2 to 30 all give scipy's float exactly
    n = min(min(len(x), len(y)) for x, y in pairs)
    xs = np.array([x[:n] for x, _ in pairs])
    ys = np.array([y[:n] for _, y in pairs])
    want = [stats.kendalltau(x, y).statistic for x, y in zip(xs, ys, strict=True)]
    assert np.array_equal(inference._tau(xs, ys), np.array(want), equal_nan=True)


# --- Hodges–Lehmann intervals, the other direction, families ------------------------------------

samples = st.lists(
    st.floats(-10, 10, allow_nan=False, allow_subnormal=False), min_size=4, max_size=30
)


@settings(max_examples=40, deadline=None)
@given(samples, st.floats(-3, 3, allow_nan=False))
def test_a_hodges_lehmann_interval_never_contradicts_its_rank_test(b, shift):
    rng = np.random.default_rng(len(b))
    a = [x + shift + float(rng.normal(0, 1)) for x in b]
    for alt in ("greater", "less"):
        o = inference.paired(a, b, alt, boot=100)
        if o.hl_low is not None:
            # the lower end excludes 0 exactly when the 'greater' test holds at 0.05
            holds = (o.p if alt == "greater" else o.p_other) < 0.05
            assert holds == (o.hl_low > 0) or abs(o.hl_low) < 1e-9
        if o.hl_high is not None:
            other = (o.p_other if alt == "greater" else o.p) < 0.05
            assert other == (o.hl_high < 0) or abs(o.hl_high) < 1e-9
        if o.hl_low is not None and o.hl_high is not None:
            assert o.hl_low <= o.hl <= o.hl_high


def test_a_hodges_lehmann_shift_is_the_median_of_walsh_averages_and_of_differences():
    d = [1.0, 2.0, 4.0]
    o = inference.paired(d, [0.0] * 3, "greater", boot=100)
    walsh = sorted([1.0, 1.5, 2.5, 2.0, 3.0, 4.0])
    assert o.hl == float(np.median(walsh))
    u = inference.unpaired([3.0, 5.0], [1.0, 2.0], "greater", boot=100)
    assert u.hl == float(np.median([2.0, 1.0, 4.0, 3.0]))
    # where the mean's bootstrap CI and the rank test part (the 4-s2), the HL
    # interval agrees with the test: skewed differences, mostly small, a few large
    skew = [-0.3] * 9 + [0.2] * 3 + [5.0] * 4
    o = inference.paired(skew, [0.0] * len(skew), "greater", boot=2000, seed=1)
    assert o.ci_low > 0 and o.p >= 0.05  # the mean's CI excludes 0, the test does not hold
    assert o.hl_low <= 0  # the interval of the test's own shift does not exclude it


def test_the_other_direction_is_tested_too():
    o = inference.paired([0.0] * 12, list(range(1, 13)), "greater", boot=100)
    assert o.p > 0.99 and o.p_other < 0.001 and o.hl_high < 0


def test_holm_and_bh_adjust_a_family():
    ps = [0.01, 0.04, 0.03, 0.005]
    holm = inference.holm(ps)
    assert holm == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert inference.bh(ps) == pytest.approx([0.02, 0.04, 0.04, 0.02])
    assert all(h >= p for h, p in zip(holm, ps, strict=True))
    assert inference.holm([]) == [] and inference.holm([0.2]) == [0.2]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1, allow_nan=False), min_size=1, max_size=20))
def test_adjusted_p_values_are_bounded_and_ordered(ps):
    holm, q = inference.holm(ps), inference.bh(ps)
    for p, h, b in zip(ps, holm, q, strict=True):
        assert p <= h + 1e-12 <= 1 + 1e-12 and p <= b + 1e-12 <= 1 + 1e-12 and b <= h + 1e-12
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    assert [holm[i] for i in order] == sorted(holm[i] for i in order)


def test_power_grows_with_runs_and_is_the_share_of_simulated_studies_that_hold():
    rng = np.random.default_rng(0)
    pool = rng.normal(0.5, 1.0, 40)
    test = lambda s: inference._wilcoxon(s, "greater")  # noqa: E731
    small, large = (inference.power(test, pool, n, 0.05, 200) for n in (5, 60))
    assert small < 0.5 < 0.9 < large <= 1.0
    assert inference.power(test, np.zeros(10) - 1.0, 30, 0.05, 50) == 0.0
