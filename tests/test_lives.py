"""backends/zenoh/lives.py: nodes that die, leave and come back, as the controller books them."""

import functools

from tartarus_py.backends.zenoh.control import PROTOCOL, Join, Status
from tartarus_py.backends.zenoh.join import JoinSlots
from tartarus_py.backends.zenoh.lives import GO_AGAIN_S, Lives

join_now = functools.partial(Join, protocol=PROTOCOL)  # a join in this version's protocol


def _status(node, t=0.0, iterations=0, solved=False, residents=0):
    return Status(node=node, t=t, solved=solved, residents=residents, done=False,
                  iterations=iterations)  # fmt: skip


def _run():
    """A run of 3 nodes, the last from elsewhere, under way, node 2 dead with 2 iPkts."""
    lives, slots, alive = Lives(), JoinSlots("r", 3, 1), {0, 1, 2}
    state, events = {2: _status(2, 4.0, 4, solved=True, residents=2)}, []
    slots.close()
    lives.leaves(2, "the brick stopped answering", 7.5, state, events)
    return lives, slots, alive, state, events


def test_a_node_that_leaves_is_dead_and_takes_its_solution_and_ipkts_with_it():
    lives, _, _, state, events = _run()
    assert lives.dead == {2: 7.5} and lives.left == {2: "the brick stopped answering"}
    assert lives.ipkts_lost == 2 and events == [(7.5, 2, False)]
    assert not state[2].solved and state[2].residents == 0
    assert not lives.died(2, 8.0, state, events)  # once


def test_a_node_comes_back_on_its_readiness_and_is_sent_go_until_it_has_started():
    lives, slots, alive, _, _ = _run()
    assert slots.answer(join_now(node=2, claim=True), alive, lives.dead).late
    # A former life's status (it was iterating) revives nothing.
    assert not lives.heard(2, _status(2, 9.0, 9), False, slots, alive, 10.0, 50.0)
    assert 2 in lives.dead
    assert lives.heard(2, _status(2), False, slots, alive, 10.0, 50.0)  # its readiness: go
    assert 2 not in lives.dead
    assert lives.rejoined == [
        {"node": 2, "left_t": 7.5, "back_t": 10.0, "reason": "the brick stopped answering"}
    ]
    assert not lives.heard(2, _status(2), False, slots, alive, 10.0, 50.0 + GO_AGAIN_S / 2)
    assert lives.heard(2, _status(2), False, slots, alive, 10.0, 50.0 + GO_AGAIN_S)  # again
    assert not lives.heard(2, _status(2, 11.0), False, slots, alive, 11.0, 52.0)  # started
    assert not lives.heard(2, _status(2), False, slots, alive, 11.0, 60.0)
    assert len(lives.rejoined) == 1


def test_nobody_comes_back_to_a_run_that_ends():
    lives, slots, alive, _, _ = _run()
    assert slots.answer(join_now(node=2, claim=True), alive, lives.dead).late
    slots.over = True  # the run reached its last iteration since the claim
    assert not lives.heard(2, _status(2), False, slots, alive, 99.5, 50.0)
    assert lives.dead == {2: 7.5} and lives.rejoined == []


def test_before_go_a_node_back_in_a_dead_place_is_no_return():
    lives, slots, alive = Lives(), JoinSlots("r", 2, 1), {0, 1}
    lives.leaves(1, "forged", 0.0, {}, [])
    assert not slots.answer(join_now(node=1, claim=True), alive, lives.dead).late
    assert not lives.heard(1, _status(1), False, slots, alive, None, 1.0)  # go comes anyway
    assert lives.dead == {} and lives.left == {} and lives.rejoined == []
