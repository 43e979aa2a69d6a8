"""Learning robots as processes (tartarus_py/robot_node.py, robot_swarm.py): an NXT robot
through nxt-python and the emulated brick, SIGTERM safety, and swarms sharing over zenoh."""

import json
import signal
import subprocess
import time

import pytest
from conftest import cli
from test_nxt_body import Emulator

FAST = ["--period", "0.01", "--test-steps", "20"]


def _end(proc, sig=signal.SIGTERM):
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


def test_an_s1_training_runs_end_to_end_through_the_emulated_brick(tmp_path, marker):
    _, env = marker
    emu = cli("nxt-emulator", "--time-scale", "10", env=env)
    try:
        path = emu.stdout.readline().strip()
        assert path.startswith("/dev/"), emu.stderr.read()
        robot = cli(
            "node",
            "--id",
            "0",
            "--body",
            "nxt",
            "--nxt-device",
            path,
            "--scenario",
            "s1",
            "--iterations",
            "3",
            *FAST,
            "--out",
            str(tmp_path / "r"),
            env=env,
        )
        out, err = robot.communicate(timeout=120)
        assert robot.returncode == 0, err
        assert "robot 0:" in out and "3 iterations" in out
    finally:
        _end(emu)
    events = (tmp_path / "r" / "events.jsonl").read_text().splitlines()
    assert len(events) == 3 and json.loads(events[0])["event"] == "created"
    result = json.loads((tmp_path / "r" / "result.json").read_text())
    assert result["body"] == "nxt" and result["antibodies"] >= 1 and result["epsilon"] == 0.45


def test_sigterm_stops_the_motors(tmp_path, marker):
    _, env = marker
    emu = Emulator()
    try:
        robot = cli(
            "node",
            "--id",
            "0",
            "--body",
            "nxt",
            "--nxt-device",
            emu.path,
            "--scenario",
            "s1",
            "--iterations",
            "1000",
            *FAST,
            "--out",
            str(tmp_path / "r"),
            env=env,
        )
        deadline = time.monotonic() + 30
        while not any(emu.powers()) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert any(emu.powers()), "the robot never drove"
        _, err = _end(robot)
        assert robot.returncode == 143, err
        assert emu.powers() == [0, 0, 0]
    finally:
        emu.close()


def test_a_device_that_is_not_a_brick_exits_2_with_one_line(tmp_path, marker):
    _, env = marker
    robot = cli(
        "node",
        "--id",
        "0",
        "--body",
        "nxt",
        "--nxt-device",
        "/dev/null",
        "--out",
        str(tmp_path / "r"),
        env=env,
    )
    _, err = robot.communicate(timeout=60)
    assert robot.returncode == 2 and err.count("\n") == 1 and "NXT brick" in err, err


@pytest.mark.parametrize("sharing", ["bcast", "ipkt"])
def test_three_emulated_nxt_robots_share_antibodies_over_zenoh(tmp_path, marker, sharing):
    _, env = marker
    out = tmp_path / "swarm"
    proc = cli(
        "learn",
        "--body",
        "emulated-nxt",
        "--backend",
        "zenoh",
        "--robots",
        "3",
        "--sharing",
        sharing,
        "--ipkts",
        "3",
        "--scenario",
        "s3",
        "--iterations",
        "14",
        "--time-scale",
        "10",
        *FAST,
        "--runs",
        "1",
        "--out",
        str(out),
        env=env,
    )
    stdout, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    results = json.loads((out / "swarm.json").read_text())
    assert sorted(r["robot"] for r in results) == [0, 1, 2]
    for r in results:
        assert r["rejected"] == {} and r["body"] == "nxt"
        if sharing == "bcast":
            # Each robot's XRep received the other two robots' antibodies.
            assert set(r["sources"]) == {0, 1, 2} - {r["robot"]}, r
    if sharing == "ipkt":
        assert sum(r["sent"].get("Migrate", 0) for r in results) >= 3
        assert sum(r["received"] for r in results) > 0


def test_a_robot_learns_on_without_the_router_and_shares_again_when_it_is_back(tmp_path, marker):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": "ab" * 32}
    router = cli("router", "--listen", "tcp/127.0.0.1:0", env=env)
    loc = router.stdout.readline().split()[-1]
    emus = [Emulator(), Emulator()]
    robots = []
    try:
        for i, e in enumerate(emus):
            robots.append(
                cli(
                    "node",
                    "--id",
                    str(i),
                    "--body",
                    "nxt",
                    "--nxt-device",
                    e.path,
                    "--connect",
                    loc,
                    "--sharing",
                    "bcast",
                    "--scenario",
                    "s1",
                    "--tau",
                    "20",
                    "--recovery",
                    "2",
                    "--iterations",
                    "60",
                    *FAST,
                    "--out",
                    str(tmp_path / f"r{i}"),
                    env=env,
                )
            )
        events = tmp_path / "r0" / "events.jsonl"
        deadline = time.monotonic() + 60
        while (not events.exists() or len(events.read_text().splitlines()) < 6) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.05)
        _end(router)
        t_down = time.time()
        time.sleep(2.0)
        router = cli("router", "--listen", loc, env=env)  # the same address again
        assert router.stdout.readline().startswith("tartarus router: listening on")
        t_up = time.time()
        for r in robots:
            _, err = r.communicate(timeout=120)
            assert r.returncode == 0, err
    finally:
        for r in robots:
            _end(r)
        _end(router)
        for e in emus:
            e.close()
    recs = [json.loads(line) for line in events.read_text().splitlines()]
    assert len(recs) == 60
    down = [e for e in recs if t_down < e["t"] < t_up]
    assert len(down) >= 2, "the robot did not learn on while the router was away"
    at_up = max((e["received"] for e in recs if e["t"] <= t_up), default=0)
    assert any(e["received"] > at_up for e in recs if e["t"] > t_up + 0.5), (
        "no antibodies arrived after the router came back"
    )
