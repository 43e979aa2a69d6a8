import numpy as np
from harness import TASK, learner, solved_weights


def test_social_step_takes_the_most_recent_controller():
    lrn = learner(1, p_reeval=0.0, p_social=1.0)
    good = solved_weights()
    lrn.receive(np.zeros(13))
    lrn.receive(good)
    lrn.step()
    assert np.allclose(lrn.es.champion, good)
    assert len(lrn.inbox) == 1


def test_inbox_keeps_the_newest():
    lrn = learner(1)
    for k in range(25):
        lrn.receive(np.full(13, float(k)))
    assert len(lrn.inbox) == 20 and lrn.inbox[0][0] == 5.0


def test_offer_is_evaluated_by_the_next_evaluation_and_the_fitter_offer_wins():
    lrn = learner(2, p_reeval=0.0)
    good = solved_weights()
    lrn.offer(np.zeros(13), 1.0)
    lrn.offer(good, TASK.evaluate(good)[0])
    lrn.offer(np.ones(13), 0.5)
    lrn.step()  # the evaluation under way when the offers came
    assert not np.allclose(lrn.es.champion, good)
    lrn.step()
    assert np.allclose(lrn.es.champion, good) and lrn.es.solved


def test_encapsulated_learner_never_takes_social_steps():
    lrn = learner(3, p_social=0.0)
    lrn.receive(solved_weights())
    for _ in range(30):
        lrn.step()
    assert len(lrn.inbox) == 1
