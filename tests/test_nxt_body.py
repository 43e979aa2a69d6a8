"""The NXT body (scenarios/nxt_body.py) through the unmodified nxt-python library, against the
emulated brick (scenarios/nxt_emulator.py) on a pseudo-terminal."""

import math
import os
import threading
import time
from dataclasses import replace as dataclass_replace

import pytest

from tartarus_py.scenarios.arena import Arena, ArenaConfig
from tartarus_py.scenarios.body import check_body
from tartarus_py.scenarios.nxt_body import (
    BrickError,
    LowBattery,
    NxtBody,
    map_colour,
    map_ultrasonic,
)
from tartarus_py.scenarios.nxt_emulator import Brick, open_pty, serve

NO_NOISE = ArenaConfig(us_noise=0.0, ls_noise=0.0, pucks_min=0, pucks_max=0)


class Emulator:
    """An emulated brick served from a thread of the test process (so tests can look at it)."""

    def __init__(self, pose=(1.0, 0.5, 0.0), **brick_kw):
        self.arena = Arena(NO_NOISE)
        self.arena.reset(0, [pose])
        self.brick = Brick(self.arena, **brick_kw)
        self.master, self.slave, self.path = open_pty()
        self._stop = False
        self.thread = threading.Thread(
            target=serve, args=(self.brick, self.master, lambda: self._stop), daemon=True
        )
        self.thread.start()

    def halt(self):
        """The brick stops answering (its program hangs, its battery dies)."""
        self._stop = True
        self.thread.join(2)

    def close(self):
        self.halt()
        os.close(self.master)
        os.close(self.slave)

    def powers(self):
        return [o.power for o in self.brick.outputs]


@pytest.fixture
def emu():
    e = Emulator()
    yield e
    e.close()


def test_the_nxt_body_keeps_the_body_contract(emu):
    with NxtBody.connect(emu.path, period=0.0) as body:
        check_body(body, steps=5)
    assert emu.powers() == [0, 0, 0]


def test_motor_commands_move_the_emulated_robot(emu):
    a = emu.arena
    with NxtBody.connect(emu.path, period=0.05) as body:
        body.reset()
        x0 = a.x[0]
        for _ in range(10):
            r = body.step(1.0, 1.0)
        assert a.x[0] > x0 + 0.05  # forward along +x
        assert r.speed_left > 0.5 and r.speed_right > 0.5  # from the tachometers
        th0 = a.th[0]
        for _ in range(5):
            body.step(-1.0, 1.0)
        assert abs(math.remainder(a.th[0] - th0, math.tau)) > 0.3  # turned left in place
    assert emu.powers()[1:] == [0, 0]


def test_the_four_sensors_read_what_the_arena_says(emu):
    a = emu.arena
    with NxtBody.connect(emu.path, period=0.0) as body:
        r = body.reset()
        truth = a.read(0)
        assert r.us == pytest.approx(truth.us, abs=1.0)
        assert r.ls_left == pytest.approx(truth.ls_left, abs=1.0)
        assert r.ls_right == pytest.approx(truth.ls_right, abs=1.0)
        assert r.ls_left > r.ls_right  # the light (1, 1) is on the robot's left
        assert r.cs == 7
        a.px, a.py, a.held_by = [a.x[0] + 0.12], [a.y[0]], [0]
        a.holding = [0]
        assert body.reset().cs == 3  # a yellow puck in the gripper


def test_colour_and_ultrasonic_mappings():
    assert map_ultrasonic(255) == 200.0 and map_ultrasonic(230) == 200.0
    assert map_ultrasonic(37) == 37.0 and map_ultrasonic(0) == 0.0
    assert map_colour(4) == 3  # NXT yellow is the paper's 3
    assert all(map_colour(c) == 7 for c in (0, 1, 2, 3, 5, 6))
    far = Emulator(pose=(0.2, 0.2, math.radians(45)))  # 2.3 m of diagonal: no echo
    try:
        with NxtBody.connect(far.path, period=0.0) as body:
            assert body.reset().us == 200.0
    finally:
        far.close()


def test_motors_stop_when_the_learner_raises(emu):
    class LearnerBug(Exception):
        pass

    with pytest.raises(LearnerBug):
        with NxtBody.connect(emu.path, period=0.0) as body:
            body.step(0.8, 0.8)
            assert emu.powers()[1:] == [56, 56]  # 70 % cap
            raise LearnerBug("the learner raised mid-run")
    assert emu.powers() == [0, 0, 0]


def test_the_watchdog_stops_a_stalled_loop(emu):
    with NxtBody.connect(emu.path, period=0.0, watchdog=0.3) as body:
        body.step(1.0, 1.0)
        time.sleep(0.8)
        assert emu.powers()[1:] == [0, 0] and body.watchdog_stops == 1


def test_low_battery_stops_the_motors_and_raises():
    low = Emulator(battery_mv=6100)
    try:
        with NxtBody.connect(low.path, period=0.0, battery_every=3) as body:
            with pytest.raises(LowBattery, match="6100 mV"):
                for _ in range(5):
                    body.step(1.0, 1.0)
            assert low.powers()[1:] == [0, 0]
    finally:
        low.close()


@pytest.mark.parametrize("path", ["/dev/null", "missing"])
def test_a_device_that_is_not_a_brick_is_a_clear_error(path, tmp_path):
    target = str(tmp_path / "nothing-here") if path == "missing" else path
    with pytest.raises(BrickError) as exc:
        NxtBody.connect(target, timeout=0.3)
    assert "\n" not in str(exc.value)


def test_a_regular_file_is_not_a_brick(tmp_path):
    f = tmp_path / "brick"
    f.write_bytes(b"")
    with pytest.raises(BrickError):
        NxtBody.connect(str(f), timeout=0.3)


def test_a_brick_that_stops_answering_mid_run_is_a_clear_error(emu):
    body = NxtBody.connect(emu.path, period=0.0, timeout=0.3)
    body.step(0.5, 0.5)
    emu.halt()
    t0 = time.monotonic()
    with pytest.raises(BrickError, match="stopped answering"):
        body.step(0.5, 0.5)
    assert time.monotonic() - t0 < 5
    body.close()


def test_an_out_of_range_reading_is_a_counted_fault(emu, monkeypatch):
    orig = emu.brick._input_values

    def bright(port):
        data = bytearray(orig(port))
        if port == emu.brick.wiring.ls_left:
            data[9:11] = (150).to_bytes(2, "little", signed=True)  # scaled value
        return bytes(data)

    monkeypatch.setattr(emu.brick, "_input_values", bright)
    with NxtBody.connect(emu.path, period=0.0) as body:
        r = body.reset()
        assert r.ls_left == 100.0 and body.faults["light"] == 1


@pytest.mark.slow
def test_a_repertoire_learned_in_s1_behaves_on_an_emulated_nxt_as_it_does_in_sim():
    """Issue 20, point 8: the same repertoire, tested through nxt-python on an emulated brick
    of the same world, earns a reward per step within the spread of its simulated tests."""
    from types import SimpleNamespace

    from tartarus_py.config import LearnConfig, LearnParams
    from tartarus_py.core.seeds import RunSeeds
    from tartarus_py.experiments.robots.experiment import LearningRobots, arena_config
    from tartarus_py.experiments.robots.runs import plan_learn
    from tartarus_py.experiments.robots.testing import _sensed_only, _test_once
    from tartarus_py.scenarios.sim_body import SimBody
    from tartarus_py.scenarios.tasks import SCENARIOS

    (spec,) = plan_learn(LearnConfig(params=LearnParams(scenario="s1"), runs=1, seed=0))
    p = dataclass_replace(spec.params, test_steps=300)
    exp = LearningRobots(spec)
    node = exp.build_node(0, RunSeeds(spec.run_seed, 1), {})
    for _ in range(spec.params.iterations):
        node.on_iteration(0.0)
    learner, sc = node.learner, SCENARIOS["s1"]
    node.close()
    cfg = arena_config(p)
    sim = []
    for k in range(8):
        body = SimBody(Arena(cfg))
        trainer = SimpleNamespace(body=body, learner=learner, threshold=0.0)
        sim.append(_test_once(trainer, 500 + k, p, sc, True)["reward"])
    scale = 10.0
    arena = Arena(cfg)
    arena.reset(500)
    brick = Brick(arena, time_scale=scale)
    master, slave, path = open_pty()
    stop = [False]
    thread = threading.Thread(target=serve, args=(brick, master, lambda: stop[0]), daemon=True)
    thread.start()
    try:
        with NxtBody.connect(path, period=cfg.dt / scale, time_scale=scale) as body:
            trainer = SimpleNamespace(body=body, learner=learner, threshold=0.0)
            nxt = _sensed_only(trainer, 500, p, sc)
    finally:
        stop[0] = True
        thread.join(2)
        os.close(master)
        os.close(slave)
    lo, hi = min(sim), max(sim)
    assert lo - 0.05 <= nxt["reward"] <= hi + 0.05, (nxt["reward"], sorted(sim))
    assert nxt["term_f_light"] > 0.05  # it saw the lamp through the NXT's light sensors
