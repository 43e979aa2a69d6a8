"""core/clock.py: a node's iteration schedule, the same numbers whichever backend reads it, and
a run's epochs and cap as the zenoh controller, its nodes and its record read them."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.core.clock import IterationClock, RunClock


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


@given(st.sampled_from([1.0, 2.5, 5.0, 7.0]), st.floats(-3.0, 500.0))
def test_a_run_clocks_epoch_holds_now_and_is_published_ahead(every, now):
    clock = RunClock(every, 40, 0.1)
    e = clock.epoch_at(now)
    assert e == (max(0, math.floor(now / every)))
    # the controller publishes epoch k once epoch k - ahead has begun, never before
    for made in range(6):
        assert clock.publish_next(now, made, 3) == (now >= (made - 3) * every)
    if now >= 0:
        assert clock.start_of(e) <= now < clock.start_of(e + 1)
        assert clock.publish_next(now, e + 3, 3) and not clock.publish_next(now, e + 4, 3)


def test_a_run_clocks_cap():
    clock = RunClock(5.0, 40, 0.1)
    assert not clock.last_begun(39.0) and clock.last_begun(39.01)
    assert clock.limit == 40 * 1.1 + 3.0  # every iteration at its longest, and slack
