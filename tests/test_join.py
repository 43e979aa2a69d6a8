"""Joining a run from elsewhere (tartarus_py/backends/zenoh/join.py): the controller's book of
the ids it keeps for nodes that join, as pure logic."""

from tartarus_py.backends.zenoh.control import Join, Refused, Slot
from tartarus_py.backends.zenoh.join import JoinSlots


def test_a_joiner_gets_a_free_kept_id_and_a_second_cannot_take_it():
    book = JoinSlots("r1", nodes=5, join=2)  # ids 3 and 4 wait for nodes from elsewhere
    assert book.answer(Join(node=-1, claim=False), alive={0, 1, 2}) == Slot(run="r1", node=-1)
    assert book.answer(Join(node=-1, claim=True), alive={0, 1, 2}) == Slot(run="r1", node=3)
    # Claimed but not yet alive: the next one gets the other id, then there is none.
    assert book.answer(Join(node=-1, claim=True), alive={0, 1, 2}) == Slot(run="r1", node=4)
    refused = book.answer(Join(node=-1, claim=True), alive={0, 1, 2})
    assert isinstance(refused, Refused) and "no free place" in refused.reason
    assert book.answer(Join(node=-1, claim=False), alive={0, 1, 2}) is None  # no longer waits


def test_claims_of_ids_that_are_alive_started_here_or_out_of_the_run_are_refused():
    book = JoinSlots("r1", nodes=5, join=2)
    for node, why in ((3, "alive already"), (1, "alive already"), (2, "started by its controller")):
        answer = book.answer(Join(node=node, claim=True), alive={0, 1, 3})
        assert isinstance(answer, Refused) and why in answer.reason, (node, answer)
    answer = book.answer(Join(node=9, claim=True), alive=set())
    assert isinstance(answer, Refused) and "not in run r1 (0..4)" in answer.reason
    assert book.answer(Join(node=4, claim=True), alive={0, 1, 3}) == Slot(run="r1", node=4)


def test_once_the_run_has_started_nobody_joins():
    book = JoinSlots("r1", nodes=3, join=1)
    book.close()
    assert book.answer(Join(node=-1, claim=False), alive=set()) is None
    answer = book.answer(Join(node=2, claim=True), alive=set())
    assert isinstance(answer, Refused) and "has started" in answer.reason
