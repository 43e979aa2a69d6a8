from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.core.replay import WINDOW, ReplayWindow


@given(st.lists(st.tuples(st.integers(0, 3), st.integers(-2, 3 * WINDOW)), max_size=300))
def test_a_frame_number_is_fresh_once_within_the_window_and_never_outside(events):
    """Against a model that remembers everything: fresh exactly when the number was never
    shown, is at least 1, and is not WINDOW or more below the sender's highest."""
    w, seen, top = ReplayWindow(), set(), {}
    for sender, seq in events:
        highest = top.get(sender, 0)
        expect = seq >= 1 and (sender, seq) not in seen and seq > highest - WINDOW
        assert w.fresh(sender, seq) is expect
        if expect:
            seen.add((sender, seq))
            top[sender] = max(highest, seq)


def test_in_order_frames_pass_and_every_repeat_is_caught():
    w = ReplayWindow()
    assert all(w.fresh(7, s) for s in range(1, 5000))
    assert not any(w.fresh(7, s) for s in range(4000, 5000))  # the last WINDOW frames again
    assert not w.fresh(7, 1)  # far older than the window
    assert w.fresh(8, 1)  # senders are independent


def test_reordering_within_the_window_is_tolerated():
    w = ReplayWindow()
    assert w.fresh(1, 10) and w.fresh(1, 3) and w.fresh(1, 9) and not w.fresh(1, 3)
