import numpy as np

from tartarus_py.agents.es import OnlineES


def _es(**kw):
    return OnlineES(np.zeros(3), 1.0, False, 1.0, 0.01, 4.0, 4.0, **kw)


def test_winning_mutant_becomes_champion_and_resets_sigma():
    es = _es()
    assert es.tell(np.ones(3), 2.0, True, mutant=True)
    assert es.fitness == 2.0 and es.solved and es.sigma == 0.01


def test_losing_mutant_doubles_sigma_up_to_the_cap():
    es = _es()
    for expected in (2.0, 4.0, 4.0):
        assert not es.tell(np.ones(3), 0.5, False, mutant=True)
        assert es.sigma == expected
    assert np.all(es.champion == 0)


def test_losing_foreign_challenger_leaves_sigma():
    es = _es()
    es.tell(np.ones(3), 0.5, False, mutant=False)
    assert es.sigma == 1.0


def test_mutants_are_clipped_to_the_bound():
    es = _es()
    es.sigma = 4.0
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert np.all(np.abs(es.mutant(rng)) <= 4.0)


def test_reevaluation_replace_or_blend():
    es = _es()
    es.reevaluated(3.0)
    assert es.fitness == 3.0
    blend = _es(blend=True)
    blend.reevaluated(3.0)
    assert np.isclose(blend.fitness, 0.8 * 1.0 + 0.2 * 3.0)
