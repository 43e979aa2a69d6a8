"""Per-run measures of a study (analysis/measures.py): each existence check is true on events
that have the thing and false on events that lack it."""

import pytest

from tartarus_py.analysis import measures as m

EPS = 0.4
OPEN = [0.3, 0.3, 0.9, 7 / 9]  # far from walls, no puck
WALL = [0.3, 0.3, 0.1, 7 / 9]  # a wall ahead
PUCK = [0.3, 0.3, 0.9, 3 / 9]  # a puck in the gripper
PUCK_WALL = [0.3, 0.3, 0.1, 3 / 9]
BRIGHT = [0.9, 0.8, 0.9, 7 / 9]


def ev(i, ab, event, epitope, fitness=1.0):
    return {"iteration": i, "antibody": ab, "event": event, "epitope": epitope, "fitness": fitness}


def test_open_and_obstacle_needs_both_kinds_and_a_switch_between_them():
    both = [ev(1, 1, "created", OPEN), ev(2, 2, "created", WALL), ev(3, 1, "switched", OPEN)]
    assert m.open_and_obstacle(both, EPS)
    assert not m.open_and_obstacle([ev(1, 1, "created", OPEN), ev(2, 1, "reselected", OPEN)], EPS)
    never_switch = [
        ev(1, 1, "created", OPEN),
        ev(2, 1, "reselected", OPEN),
        ev(3, 1, "reselected", OPEN),
    ]
    never_switch.append(ev(4, 2, "created", [0.3, 0.3, 0.45, 7 / 9]))  # neither kind
    assert not m.open_and_obstacle(never_switch, EPS)


def test_puck_and_pushing_obstacle_antibodies():
    assert m.puck_antibody([ev(1, 1, "created", PUCK)], EPS)
    assert not m.puck_antibody([ev(1, 1, "created", OPEN), ev(2, 2, "created", WALL)], EPS)
    assert m.pushing_obstacle_antibody([ev(1, 1, "created", PUCK_WALL)], EPS)
    assert not m.pushing_obstacle_antibody(
        [ev(1, 1, "created", PUCK), ev(2, 2, "created", WALL)], EPS
    )


def test_on_and_off_antibodies_differ_only_with_brighter_new_ones_under_the_light():
    off = [ev(10, 1, "created", OPEN)]
    new = [ev(200, 2, "created", BRIGHT), ev(201, 2, "reselected", BRIGHT)]
    assert m.on_off_differ(off + new, EPS)
    dull = [ev(200, 2, "created", OPEN), ev(201, 2, "reselected", OPEN)]
    assert not m.on_off_differ(off + dull, EPS)  # not brighter
    assert not m.on_off_differ(off + [ev(200, 1, "reselected", BRIGHT)], EPS)  # none new
    # a new bright antibody is made, but the robot goes on running its OFF set under the light
    old_set = new[:1] + [ev(i, 1, "switched", BRIGHT) for i in range(202, 206)]
    assert not m.on_off_differ(off + old_set, EPS)


def test_the_best_fitness_of_learning_speed_is_the_scenarios():
    from tartarus_py.scenarios.tasks import SCENARIOS

    assert m.MAX_REWARD == {k: sc.max_reward for k, sc in SCENARIOS.items()}


def test_off_antibodies_reselected_after_the_light_goes_off():
    evs = [ev(10, 1, "created", OPEN), ev(200, 2, "created", BRIGHT)]
    assert m.off_reselected(evs + [ev(330, 1, "switched", OPEN)], EPS)
    assert not m.off_reselected(evs + [ev(330, 2, "reselected", BRIGHT)], EPS)


def test_a_single_controller_has_no_antibody_of_any_kind():
    row = {"controller": "single", "epsilon": EPS, "robots_detail": [{"robot": 0}]}
    assert m.LEARN_MEASURES["puck_antibody"].of(row, {0: [ev(1, 0, "single", PUCK)]}) == 0.0


def test_an_existence_measure_is_the_share_of_robots_that_have_it():
    row = {"controller": "immune", "epsilon": EPS, "robots_detail": [{"robot": 0}, {"robot": 1}]}
    events = {0: [ev(1, 1, "created", PUCK)], 1: [ev(1, 1, "created", OPEN)]}
    assert m.LEARN_MEASURES["puck_antibody"].of(row, events) == 0.5


def test_censored_eta_ranks_after_every_converged_run():
    eta = m.EMULATE_MEASURES["eta"]
    assert eta.of({"eta": None, "censored": True, "iterations": 2000}, {}) == 2001.0
    assert eta.of({"eta": 12.5, "censored": False, "iterations": 2000}, {}) == 12.5


@pytest.mark.parametrize("name", sorted(m.LEARN_MEASURES))
def test_every_learning_measure_has_a_doc(name):
    assert m.LEARN_MEASURES[name].doc
