"""core/clock.py: a node's iteration schedule, the same numbers whichever backend reads it."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.core.clock import IterationClock


@given(st.integers(0, 2**32), st.sampled_from([0.0, 0.1, 0.5]), st.integers(1, 30))
def test_ticks_fall_where_the_sim_backends_timeouts_fall(seed, jitter, cap):
    clock = IterationClock(np.random.default_rng(seed), jitter, cap)
    events, times = [], []
    while not clock.finished:
        times.append(clock.next_at)
        events.append(clock.tick())
    # the sim backend: wait the phase, then each interval, adding in the same order
    rng = np.random.default_rng(seed)
    now, expect = float(rng.random()), []
    expect.append(now)
    for _ in range(cap):
        now += 1.0 + jitter * (2.0 * rng.random() - 1.0) if jitter else 1.0
        expect.append(now)
    assert times == expect[: len(times)]  # to the bit
    assert events == ["start", *["iterate"] * (cap - 1), "last"]
    gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
    assert all(1 - jitter - 1e-9 <= g <= 1 + jitter + 1e-9 for g in gaps)


def test_timers_come_due_in_order_and_with_the_schedule():
    clock = IterationClock(np.random.default_rng(0), 0.0, 3)
    clock.set_timer(2.5, "b")
    clock.set_timer(1.5, "a")
    clock.set_timer(1.5, "a2")  # the same time: in the order set
    assert clock.next_due() == clock.phase
    assert clock.pop_timer(1.4) is None
    assert [clock.pop_timer(2.0), clock.pop_timer(2.0), clock.pop_timer(2.0)] == ["a", "a2", None]
    while not clock.finished:
        clock.tick()
    assert clock.next_due() == 2.5 and clock.pop_timer(3.0) == "b" and clock.next_due() is None


def test_a_node_back_in_a_run_under_way_counts_what_it_missed_and_starts_at_once():
    clock = IterationClock(np.random.default_rng(1), 0.1, 10)
    clock.resume_at(6.3, 6)
    assert clock.next_at == 6.3 and clock.tick() == "start"
    assert [clock.tick() for _ in range(4)] == ["iterate", "iterate", "iterate", "last"]
    assert clock.finished
