"""backends/zenoh/liveness.py: who the controller gives up on, judged from signed frames."""

from tartarus_py.backends.zenoh.liveness import GONE_GRACE_S, HUNG_S, Heartbeats


def _beats(silences: dict[int, float], at: float = 100.0) -> Heartbeats:
    hb = Heartbeats(period=0.1)
    for node, silence in silences.items():
        hb.beat(node, at - silence)
    return hb


def _silent(hb, at=100.0, here=range(100), busy=()):
    return dict(hb.silent(at, set(here), set(), lambda i: i in busy))


def test_a_stopped_node_among_peers_heard_is_evicted_as_hung():
    hb = _beats({**{i: 0.4 for i in range(20)}, 7: HUNG_S + 0.5})
    assert _silent(hb) == {7: True}
    assert _silent(hb, busy={7}) == {}  # a robot in its test phase is not judged


def test_a_loaded_machine_that_slows_every_node_evicts_nobody():
    # Every node 5-9 s late (another CPU-bound job; or the controller itself held up): the
    # same silences that would have evicted all of them before.
    hb = _beats({i: 5.0 + (i % 5) for i in range(100)})
    assert _silent(hb) == {}
    # ... but one of them stopped for good is still given up on once it is far out of line.
    hb.beat(3, 100.0 - 60.0)
    assert _silent(hb) == {3: True}


def test_a_node_from_elsewhere_silent_past_its_grace_is_dead_not_hung():
    hb = _beats({0: 0.2, 1: 0.3, 2: 0.25, 9: GONE_GRACE_S + 1.0})
    assert _silent(hb, here={0, 1, 2}) == {9: False}


def test_a_robot_riding_out_a_bluetooth_stall_is_not_taken_for_gone():
    """Issue 22: a robot's body retries a silent brick for up to GIVE_UP_S, sending nothing;
    it was judged dead after 5 s, so a stall it rode out left it out of the run for good."""
    from tartarus_py.scenarios.nxt_body import GIVE_UP_S

    assert GONE_GRACE_S > GIVE_UP_S
    hb = _beats({0: 0.2, 1: 0.3, 2: 0.25, 9: GIVE_UP_S})
    assert _silent(hb, here={0, 1, 2}) == {}
    # ... in the middle of a long iteration (a robot's evaluation of 3 s), on top of it.
    slow = Heartbeats(period=3.0)
    for node, silence in {0: 0.2, 1: 0.3, 2: 0.25, 9: GIVE_UP_S + 3.0}.items():
        slow.beat(node, 100.0 - silence)
    assert _silent(slow, here={0, 1, 2}) == {}


def test_nodes_still_heard_keep_a_collect_waiting_and_silent_ones_do_not():
    """Quiesce and collect wait past their deadline only while every node waited for is heard
    (backends/zenoh/ending.py, `wait_for`): a node draining a long queue beats on."""
    h = Heartbeats(period=0.1)
    for i in range(3):
        h.beat(i, 10.0)
    assert h.heard_all([0, 1, 2], 12.9)  # within hung_s (3 s)
    assert not h.heard_all([0, 1, 2], 13.1)
    h.beat(2, 13.0)
    assert h.heard_all([2], 13.1) and not h.heard_all([1, 2], 13.1)
    assert not h.heard_all([7], 13.1)  # never heard: not working
    assert h.heard_all([], 99.0)
