"""The arena simulator (scenarios/arena.py) behind the body contract (scenarios/body.py)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.body import CS_DEFAULT, CS_PUCK, Reading, check_body
from tartarus_py.scenarios.sim_body import SimBody

NO_NOISE = ArenaConfig(us_noise=0.0, ls_noise=0.0)


def _body(x, y, heading_deg, cfg=NO_NOISE):
    body = SimBody(Arena(cfg))
    body.pose = (x, y, math.radians(heading_deg))
    return body


def test_sim_body_keeps_the_contract():
    check_body(SimBody())


def test_same_seed_same_world_and_readings():
    def run(seed):
        body = SimBody()
        out = [body.reset(seed)]
        out += [body.step(0.8, 0.3) for _ in range(50)]
        return out, body.arena.px[:]

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_ultrasonic_reads_the_distance_to_the_wall_ahead_in_cm():
    body = _body(1.0, 1.0, 0.0)  # facing +x, the wall at x = 2
    r = body.reset(0)
    assert r.us == pytest.approx((2.0 - 1.0 - 0.09) * 100, abs=0.01)
    far = _body(0.2, 0.2, 45.0).reset(0)
    assert far.us == 200.0  # 2.3 m of diagonal is beyond the sensor's 200


def test_light_sensors_see_the_side_the_light_is_on_and_only_ambient_when_off():
    body = _body(1.0, 0.4, 0.0)  # facing +x; the light (1, 1) is on the robot's left
    r = body.reset(0)
    assert r.ls_left > r.ls_right > NO_NOISE.ambient
    near = _body(1.0, 0.9, 90.0).reset(0)
    assert min(near.ls_left, near.ls_right) > max(r.ls_left, r.ls_right)
    body.arena.light_on = False
    off = body.step(0.0, 0.0)
    assert off.ls_left == off.ls_right == NO_NOISE.ambient


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=150),
    st.integers(0, 2**32 - 1),
)
def test_robots_and_pucks_never_leave_the_arena(commands, seed):
    arena = Arena(ArenaConfig(), robots=2)
    arena.reset(seed)
    c = arena.cfg
    for cmd in commands:
        arena.step([cmd, (cmd[1], cmd[0])])
        for i in range(2):
            assert c.robot_radius - 1e-9 <= arena.x[i] <= c.size - c.robot_radius + 1e-9
            assert c.robot_radius - 1e-9 <= arena.y[i] <= c.size - c.robot_radius + 1e-9
            sl, sr = arena.v[i]
            assert -1 <= sl <= 1 and -1 <= sr <= 1
        for x, y in zip(arena.px, arena.py, strict=True):
            assert 0 <= x <= c.size and 0 <= y <= c.size
        assert sum(h >= 0 for h in arena.holding) == sum(h >= 0 for h in arena.held_by)


def test_pressing_against_a_wall_measures_no_speed_and_counts_one_contact():
    body = _body(1.89, 1.0, 0.0)  # nose at the wall x = 2
    body.reset(0)
    for _ in range(10):
        r = body.step(1.0, 1.0)
    assert abs(r.speed_left + r.speed_right) / 2 < 0.05 and r.us < 2
    a = body.arena
    assert a.wall_contacts[0] == 1 and a.wall_steps[0] == 10
    free = body.step(-1.0, -1.0)  # backing away is real motion
    assert free.speed_left == pytest.approx(-1.0, abs=0.01)


def test_a_puck_ahead_is_captured_carried_and_left_behind_when_backing():
    body = _body(0.5, 1.0, 0.0)
    body.reset(0)
    a = body.arena
    a.px, a.py = [0.75], [1.0]
    a.held_by, a.holding = [-1], [-1]
    r = None
    for _ in range(10):
        r = body.step(0.7, 0.7)
    assert r.cs == CS_PUCK and a.holding[0] == 0
    assert math.hypot(a.px[0] - a.x[0], a.py[0] - a.y[0]) == pytest.approx(0.12)
    for _ in range(3):
        r = body.step(-0.5, -0.5)
    assert r.cs == CS_DEFAULT and a.holding[0] == -1


def test_a_puck_touching_the_side_is_pushed_not_captured():
    body = _body(0.5, 1.0, 0.0)
    body.reset(0)
    a = body.arena
    a.px, a.py = [0.7], [1.08]  # ahead but off the gripper's width
    a.held_by, a.holding = [-1], [-1]
    y0 = a.py[0]
    for _ in range(15):
        body.step(0.7, 0.7)
    assert a.holding[0] == -1 and a.py[0] > y0
    assert math.hypot(a.px[0] - a.x[0], a.py[0] - a.y[0]) >= 0.12 - 1e-9


def test_placing_a_robot_outside_the_arena_is_an_error():
    body = _body(2.5, 1.0, 0.0)
    with pytest.raises(ValueError, match="outside the arena"):
        body.reset(0)


def test_commands_out_of_range_are_refused():
    body = SimBody()
    body.reset(0)
    for bad in (1.2, -3.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            body.step(bad, 0.0)


def test_reading_check_rejects_out_of_scale_values():
    Reading(200.0, 100.0, 0.0, 9).check()
    for bad in (
        Reading(201.0, 1, 1, 7),
        Reading(10.0, -1, 1, 7),
        Reading(10.0, 1, math.nan, 7),
        Reading(10.0, 1, 1, 10),
        Reading(10.0, 1, 1, 7, speed_left=1.5),
    ):
        with pytest.raises(ValueError):
            bad.check()


def test_robots_sharing_an_arena_do_not_overlap_and_the_grid_changes_nothing():
    def run(grid):
        arena = Arena(ArenaConfig(size=4.0), robots=12)
        arena.reset(1)
        arena._grid = grid
        for _ in range(60):
            arena.step([(1.0, 0.9 if i % 2 else 1.0) for i in range(12)])
        return arena

    a, b = run(True), run(False)
    assert a.x == pytest.approx(b.x) and a.y == pytest.approx(b.y)
    d = 2 * a.cfg.robot_radius
    for i in range(12):
        for j in range(i + 1, 12):
            assert math.hypot(a.x[i] - a.x[j], a.y[i] - a.y[j]) > d * 0.9
