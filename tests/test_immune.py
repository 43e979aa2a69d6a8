"""Algorithm 1 (agents/immune.py) and the baseline (agents/single.py), driven step by step with
hand-made readings."""

import math

import numpy as np
import pytest

from tartarus_py.agents.immune import EPITOPE_SCALE, ImmuneLearner, SharedAntibody, epitope
from tartarus_py.agents.single import SingleLearner
from tartarus_py.scenarios.body import CS_MAX, LS_MAX, US_MAX, Reading

PARAMS = dict(
    tau=5,
    recovery=2,
    min_steps=1,
    c_min=0.01,
    stimulation=0.1,
    stimulation_mode="closeness",
    p_sharing=0.7,
    decay=0.0,
    p_reeval=0.2,
    reeval="replace",
    sigma0=1.0,
    sigma_min=0.01,
    sigma_max=4.0,
    weight_bound=4.0,
    init_range=1.0,
    xrep_size=50,
)
OPEN = Reading(200.0, 50.0, 50.0, 7)
WALL = Reading(5.0, 50.0, 50.0, 7)


def learner(**kw):
    return ImmuneLearner(np.random.default_rng(0), epsilon=0.4, **{**PARAMS, **kw})


def iterate(lrn, readings, reward=1.0):
    """Run control steps over `readings` until an iteration ends; return the steps taken."""
    for n, r in enumerate(readings, 1):
        left, right = lrn.act(r)
        assert -1 <= left <= 1 and -1 <= right <= 1
        if lrn.feedback(r, reward):
            return n
    raise AssertionError("the iteration did not end")


def test_an_empty_repertoire_creates_an_antibody_for_the_epitope():
    lrn = learner()
    assert iterate(lrn, [OPEN] * 20) == 2 + 5  # recovery, then τ scored steps
    ab = lrn.irep[0]
    assert ab.id == 1 and ab.paratope == tuple(epitope(OPEN))
    assert lrn.log[0]["event"] == "created" and not lrn.log[0]["aborted"]
    assert ab.es.fitness == pytest.approx(5.0)  # mean reward 1 x τ


def test_leaving_the_active_region_aborts_and_a_new_region_gets_its_own_antibody():
    lrn = learner()
    iterate(lrn, [OPEN] * 20)
    steps = iterate(lrn, [OPEN, OPEN, OPEN, WALL] + [WALL] * 10)
    assert steps == 4 and lrn.log[-1]["aborted"] and lrn.log[-1]["steps"] == 2
    iterate(lrn, [WALL] * 20)
    assert [ab.id for ab in lrn.irep] == [1, 2]
    assert lrn.log[-1]["event"] == "created"
    iterate(lrn, [OPEN] * 20)
    assert lrn.log[-1]["antibody"] == 1 and lrn.log[-1]["event"] == "switched"
    iterate(lrn, [OPEN] * 20)
    assert lrn.log[-1]["event"] == "reselected"


def test_a_short_aborted_evaluation_is_scored_over_all_its_steps():
    lrn = learner(min_steps=3)
    iterate(lrn, [OPEN] * 20, reward=2.0)
    # 2 recovery + 1 scored step before leaving: scored over the 3 steps, mean 2 x τ
    iterate(lrn, [OPEN, OPEN, WALL], reward=2.0)
    assert lrn.log[-1]["fitness"] == pytest.approx(10.0)


def test_candidates_are_stimulated_by_closeness():
    lrn = learner()
    iterate(lrn, [OPEN] * 20)
    ab = lrn.irep[0]
    before = ab.stim
    lrn.act(OPEN)  # selection: ψ = 0, the most stimulation
    assert ab.stim - before == pytest.approx(0.1)


def test_a_matching_foreign_antibody_is_copied_into_irep_under_a_new_id_and_xrep_clears():
    lrn = learner(p_sharing=0.0)
    iterate(lrn, [OPEN] * 20)
    w = np.full(37, 0.3)
    lrn.receive([SharedAntibody(tuple(epitope(OPEN)), w, 50.0, src=7)])
    lrn.receive([SharedAntibody((0.0, 0.0, 0.0, 0.0), w, 99.0, src=8)])  # does not match
    iterate(lrn, [OPEN] * 20)
    rec = lrn.log[-1]
    assert rec["event"] == "adopted" and rec["antibody"] == 2
    copy = lrn.irep[-1]
    assert copy.origin == 7 and np.allclose(copy.es.champion, w) and copy.evaluated
    assert lrn.xrep == [] and lrn.sources == {7, 8}


def test_decay_purges_antibodies_whose_concentration_falls_to_zero():
    lrn = learner(decay=100.0)
    iterate(lrn, [OPEN] * 20, reward=0.1)
    assert lrn.irep == [] and lrn.purged == 1


def test_only_evaluated_antibodies_above_the_threshold_are_shared():
    lrn = learner()
    iterate(lrn, [OPEN] * 20, reward=1.0)
    lrn.act(WALL)  # a new, unevaluated antibody
    shared = lrn.shareable(1.0)
    assert [s.paratope for s in shared] == [tuple(epitope(OPEN))]
    assert lrn.shareable(1000.0) == []


def test_the_test_policy_uses_the_best_candidate_and_counts_switches():
    lrn = learner()
    iterate(lrn, [OPEN] * 20)
    iterate(lrn, [WALL] * 20)
    pol = lrn.policy()
    for r in [OPEN, OPEN, WALL, WALL, OPEN]:
        pol(r)
    assert pol.switches == 2 and set(pol.used) == {1, 2}


def test_the_single_controller_runs_full_evaluations_and_never_aborts():
    one = SingleLearner(np.random.default_rng(0), **PARAMS)
    assert iterate(one, [OPEN, WALL] * 10) == 7
    assert one.log[0]["kind"] == "first" and math.isfinite(one.es.fitness)


def test_the_epitope_normalises_by_the_body_contracts_scales():
    """The learner's own copy of the sensor scales (the epitope belongs to it) must be the
    body contract's, so that every epitope of any body lies in [0, 1]^4."""
    assert EPITOPE_SCALE == (LS_MAX, LS_MAX, US_MAX, float(CS_MAX))
    full = Reading(us=US_MAX, ls_left=LS_MAX, ls_right=LS_MAX, cs=CS_MAX)
    assert epitope(full) == (1.0, 1.0, 1.0, 1.0)
    assert epitope(Reading(0.0, 0.0, 0.0, 0)) == (0.0, 0.0, 0.0, 0.0)
