"""backends/zenoh/statuses.py: what the controller keeps of the nodes' statuses."""

from collections import Counter

from tartarus_py.backends.zenoh.control import Status
from tartarus_py.backends.zenoh.statuses import RATE_BURST, StatusBook


def _status(node=1, t=0.0, solved=False, iterations=0):
    return Status(node=node, t=t, solved=solved, residents=0, done=False, iterations=iterations)


def test_only_changes_of_solved_are_events_and_progress_follows_iterations():
    rejected: Counter[str] = Counter()
    book = StatusBook(0.1, rejected)
    for k, solved in enumerate([False, False, True, True, False]):
        assert book.take(_status(t=k, solved=solved, iterations=k // 2), at=k * 0.1)
    assert book.events == [(0.0, 1, False), (2.0, 1, True), (4.0, 1, False)]
    assert book.progress[1] == (2, False, 0.4) and book.state[1].t == 4.0 and not rejected


def test_a_node_signing_statuses_as_fast_as_it_can_is_held_to_its_rate():
    rejected: Counter[str] = Counter()
    book = StatusBook(0.1, rejected)  # 42 a second, RATE_BURST at once
    taken = sum(book.take(_status(t=k, solved=k % 2 == 0), at=0.0) for k in range(100_000))
    assert taken == RATE_BURST and rejected["status-rate"] == 100_000 - RATE_BURST
    assert len(book.events) == RATE_BURST  # memory grows with what was taken only
    assert book.take(_status(node=2), at=0.0)  # other nodes are not held back
    # An honest node: 3 statuses an iteration for 1,000 iterations is never refused.
    honest = StatusBook(0.1, Counter())
    assert all(honest.take(_status(iterations=k // 3), at=k * 0.1 / 3) for k in range(3000))
