"""Learning robots as a user runs them (tartarus_py/experiments/robots/runs.py): on an NXT
through nxt-python and the emulated brick, as processes over the rewired zenoh topology, a
robot that joins a run, a robot that dies, a router that goes away, and agreement with sim."""

import json
import os
import signal
import subprocess
import sys
import time
from statistics import fmean, stdev

import pytest
from conftest import cli, marked_processes
from test_nxt_body import Emulator

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

# Quick robots: short evaluations, a short testing phase, bricks ten times faster than life.
FAST = ["--test-steps", "20", "--test-episodes", "1", "--runs", "1", "--quiet"]
SHORT = ["--tau", "20", "--recovery", "2"]


def _end(proc, sig=signal.SIGTERM):
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate()


def _row(out):
    (row,) = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    return row


def _events(out):
    return [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]


def _ppid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


# --- one robot on an NXT, in this process -------------------------------------------------


def test_one_robot_trains_and_tests_end_to_end_through_the_emulated_brick(tmp_path, marker):
    _, env = marker
    emu = cli("nxt-emulator", "--time-scale", "10", env=env)
    try:
        path = emu.stdout.readline().strip()
        assert path.startswith("/dev/"), emu.stderr.read()
        robot = cli(
            "learn",
            "--body",
            "nxt",
            "--nxt-device",
            path,
            "--time-scale",
            "10",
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
        assert "Testing phase" in out
        # An NXT body has no arena path to draw: no trajectory is promised.
        assert "evolution.png" in out and "trajectory.png" not in out, out
    finally:
        _end(emu)
    events = _events(tmp_path / "r")
    assert len(events) == 3 and events[0]["event"] == "created"
    row = _row(tmp_path / "r")
    (robot,) = row["robots_detail"]
    assert row["body"] == "nxt" and robot["body"] == "nxt" and row["epsilon"] == 0.5
    assert robot["antibodies"] >= 1 and robot["steps"] > 0
    # The brick's state reaches the row: battery, faults, watchdog stops, firmware, sleep.
    health = robot["health"]
    assert health["battery_mv"] == 8000 and health["firmware"] == "1.31"
    assert health["sleep_ms"] == 600_000 and health["faults"] == {}
    assert isinstance(health["watchdog_stops"], int)
    # On a body without an arena the testing phase measures what the robot senses itself.
    assert isinstance(row["test"]["on"]["reward"], float)
    assert row["test"]["on"]["near_light"] is None


def test_sigterm_stops_the_motors(tmp_path, marker):
    _, env = marker
    emu = Emulator()
    try:
        robot = cli(
            "learn",
            "--body",
            "nxt",
            "--nxt-device",
            emu.path,
            "--time-scale",
            "10",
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


def test_a_killed_robot_process_leaves_a_brick_that_stops_on_its_own(tmp_path, marker):
    """SIGKILL (or a crashed Pi, a Bluetooth link gone): nobody stops the motors, and the
    brick does, at the tacho limit each motor command carries (docs/nxt.md, "Safety")."""
    _, env = marker
    emu = Emulator()
    try:
        robot = cli(
            "learn", "--body", "nxt", "--nxt-device", emu.path, "--time-scale", "10",
            "--scenario", "s1", "--iterations", "1000", *FAST, "--out", str(tmp_path / "r"),
            env=env,
        )  # fmt: skip
        deadline = time.monotonic() + 30
        while not any(emu.powers()) and time.monotonic() < deadline:
            time.sleep(0.02)
        _end(robot, signal.SIGKILL)
        assert robot.returncode == -signal.SIGKILL
        # The last commands are still in force: the brick has not been told anything since.
        limits = [o.tacho_limit for o in emu.brick.outputs if o.power]
        assert limits and all(0 < t < 10_000 for t in limits), limits
        time.sleep(1.0)  # twice the bound of a command
        emu.brick.advance()  # the brick's time catches up with the wall clock
        assert emu.powers() == [0, 0, 0]
        assert all(o.run_state == 0 for o in emu.brick.outputs)
    finally:
        emu.close()


def test_a_device_that_is_not_a_brick_exits_2_with_one_line(tmp_path, marker):
    _, env = marker
    robot = cli(
        "learn", "--body", "nxt", "--nxt-device", "/dev/null", "--out", str(tmp_path / "r"), env=env
    )
    _, err = robot.communicate(timeout=60)
    assert robot.returncode == 2 and err.count("\n") == 1 and "NXT brick" in err, err


# --- robot processes over the rewired zenoh topology ----------------------------------------


def test_twelve_robot_processes_share_by_ipkts_over_the_rewired_topology(tmp_path, marker):
    mark, env = marker
    out = tmp_path / "o"
    proc = cli(
        "learn",
        "--backend",
        "zenoh",
        "--robots",
        "12",
        "--sharing",
        "ipkt",
        "--ipkts",
        "3",
        "--scenario",
        "s1",
        "--iterations",
        "40",
        *FAST,
        "--out",
        str(out),
        env=env,
    )
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    row = _row(out)
    assert row["backend"] == "zenoh" and row["dead_nodes"] == [] and row["reports_missing"] == []
    assert row["migrations"] > 0 and row["epochs"] >= 7 and row["rejected"] == {}
    assert row["by_kind"]["ipkt-migration"]["sends"] == row["migrations"]
    assert row["sends"] == row["receives"]  # unicast counting, nothing lost between processes
    assert sorted(r["robot"] for r in row["robots_detail"]) == list(range(12))
    assert len(_events(out)) == 12 * 40
    assert marked_processes(mark) == []


@pytest.mark.serial  # liveness under load: issue 21, point 9
def test_a_hundred_robot_processes_share_by_broadcast(tmp_path, marker):
    """...with another CPU-bound process running: a loaded machine slows a run, it must not
    end it (all 100 robots were recorded dead: each judged its controller gone after one
    long iteration of its own, and the controller judged robots hung that were only slow)."""
    _, env = marker
    out = tmp_path / "o"
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"], env=env)
    proc = cli(
        "learn",
        "--backend",
        "zenoh",
        "--robots",
        "100",
        "--sharing",
        "bcast",
        "--scenario",
        "s1",
        "--iterations",
        "15",
        *FAST,
        "--out",
        str(out),
        env=env,
    )
    try:
        _, err = proc.communicate(timeout=300)
    finally:
        hog.kill()
        hog.wait(10)
    assert proc.returncode == 0, err
    row = _row(out)
    assert row["dead_nodes"] == [] and row["hung_nodes"] == [] and row["complete"]
    assert len(row["robots_detail"]) == 100
    assert row["by_kind"]["antibodies"]["sends"] > 0 and row["sends"] == row["receives"]


def test_a_robot_process_killed_mid_run_is_a_dead_node_and_the_run_completes(tmp_path, marker):
    mark, env = marker
    out = tmp_path / "o"
    proc = cli(
        "learn",
        "--backend",
        "zenoh",
        "--robots",
        "6",
        "--sharing",
        "bcast",
        "--scenario",
        "s1",
        "--iterations",
        "60",
        *FAST,
        "--out",
        str(out),
        env=env,
    )
    deadline = time.monotonic() + 60
    robots = []
    while len(robots) < 6 and time.monotonic() < deadline:
        time.sleep(0.2)
        # Robot processes are the children of the launcher's forkserver.
        robots = [
            p
            for p in marked_processes(mark)
            if p != proc.pid and _ppid(p) not in (proc.pid, os.getpid())
        ]
    assert len(robots) == 6
    time.sleep(2.0)  # the run is iterating
    os.kill(sorted(robots)[2], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    row = _row(out)
    assert len(row["dead_nodes"]) == 1 and row["reports_missing"] == row["dead_nodes"]
    assert len(row["robots_detail"]) == 5


def test_three_emulated_nxt_robots_share_antibodies_over_zenoh(tmp_path, marker):
    for sharing in ("bcast", "ipkt"):
        _, env = marker
        out = tmp_path / sharing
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
            "--rewire-every",
            "1",
            "--period",
            "0.25",
            *SHORT,
            *FAST,
            "--out",
            str(out),
            env=env,
        )
        _, err = proc.communicate(timeout=240)
        assert proc.returncode == 0, err
        row = _row(out)
        assert row["body"] == "emulated-nxt" and row["rejected"] == {} and row["dead_nodes"] == []
        assert all(r["body"] == "nxt" for r in row["robots_detail"])
        received = sum(r["received"] for r in row["robots_detail"])
        assert received > 0, sharing
        for r in row["robots_detail"]:
            assert set(r["sources"]) <= {0, 1, 2} - {r["robot"]}
        if sharing == "ipkt":
            # iPkts moved between robots; how often in 14 iterations is timing's (CI saw 2)
            assert row["migrations"] >= 1


def test_a_robot_joins_a_run_and_takes_its_id_from_the_controller(tmp_path, marker):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": "ab" * 32}
    router = cli("router", "--listen", "tcp/127.0.0.1:0", env=env)
    loc = router.stdout.readline().split()[-1]
    emu = Emulator(time_scale=10)
    out = tmp_path / "o"
    joiner = launcher = None
    try:
        launcher = cli(
            "learn",
            "--backend",
            "zenoh",
            "--connect",
            loc,
            "--robots",
            "2",
            "--join",
            "1",
            "--sharing",
            "bcast",
            "--scenario",
            "s1",
            "--iterations",
            "20",
            "--period",
            "0.25",
            *SHORT,
            *FAST,
            "--out",
            str(out),
            env=env,
        )
        line = launcher.stderr.readline()
        assert "waits for 1 node" in line and "tartarus node --connect" in line, line
        run = line.split("run ")[1].split()[0]
        joiner = cli(
            "node", "--connect", loc, "--body", "nxt", "--nxt-device", emu.path,
            "--time-scale", "10", env=env,
        )  # fmt: skip
        assert joiner.stdout.readline().strip() == f"tartarus node: joined run {run} as node 1"
        # A second process claiming an id that is alive is refused, in one line.
        for claimed in ("1", "0"):
            twin = cli("node", "--connect", loc, "--run", run, "--id", claimed, env=env)
            _, err = twin.communicate(timeout=60)
            assert twin.returncode == 2 and err.count("\n") == 1, err
            assert f"node {claimed} of run {run} is alive already" in err
        _, err = launcher.communicate(timeout=180)
        assert launcher.returncode == 0, err
        _, err = joiner.communicate(timeout=30)
        assert joiner.returncode == 0, err
    finally:
        for proc in (joiner, launcher):
            if proc is not None:
                _end(proc)
        _end(router)
        emu.close()
    row = _row(out)
    assert row["dead_nodes"] == [] and row["run_id"] == run
    bodies = {r["robot"]: r["body"] for r in row["robots_detail"]}
    assert bodies == {0: "sim", 1: "nxt"}
    assert {r["robot"]: r["sources"] for r in row["robots_detail"]}.get(1) in ([0], [])


def test_a_robot_that_loses_its_brick_leaves_and_comes_back_under_way(tmp_path, marker):
    """Issue 22: a robot whose brick fails for good (here its battery goes flat; a brick
    silent past the body's retries fails the same way) tells the controller it leaves, ends
    in one line saying how to come back, and its id is free: the same command with --run
    and --id brings it back while the run goes on. Its frames are numbered above its former
    life's, so its peers take them (no `replay`); the row says when it left and came back,
    and is not complete."""
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": "ab" * 32}
    router = cli("router", "--listen", "tcp/127.0.0.1:0", env=env)
    loc = router.stdout.readline().split()[-1]
    emu, emu2 = Emulator(time_scale=10), None
    out = tmp_path / "o"
    procs = []
    try:
        launcher = cli(
            "learn", "--backend", "zenoh", "--connect", loc, "--robots", "3", "--join", "1",
            "--sharing", "bcast", "--scenario", "s1", "--iterations", "64", "--period", "0.25",
            *SHORT, *FAST, "--out", str(out), env=env,
        )  # fmt: skip
        procs.append(launcher)
        run = launcher.stderr.readline().split("run ")[1].split()[0]
        robot = ["node", "--connect", loc, "--body", "nxt", "--time-scale", "10"]
        first = cli(*robot, "--nxt-device", emu.path, env=env)
        procs.append(first)
        assert first.stdout.readline().strip() == f"tartarus node: joined run {run} as node 2"
        time.sleep(4.0)  # the run is iterating
        # Its battery goes flat (the body reads it every 50 steps). A brick closed instead
        # frees its pty's number, which another test's brick may take while this one's
        # body retries: it would drive that brick.
        emu.brick.battery_mv = 6000
        _, err = first.communicate(timeout=60)
        last = err.splitlines()[-1]
        assert first.returncode == 2 and err.count("\n") <= 3, err  # and the watchdog's warning
        assert last.startswith("tartarus node: error: battery at 6000 mV, below 6500 mV"), err
        assert f"node 2 left run {run}" in last and f"--run {run} --id 2" in last, err
        emu2 = Emulator(time_scale=10)  # the robot with a fresh battery
        again = cli(*robot, "--nxt-device", emu2.path, "--run", run, "--id", "2", env=env)
        procs.append(again)
        assert again.stdout.readline().strip() == f"tartarus node: joined run {run} as node 2"
        _, err = launcher.communicate(timeout=180)
        assert launcher.returncode == 0, err
        _, err = again.communicate(timeout=30)
        assert again.returncode == 0, err
    finally:
        for proc in reversed(procs):
            _end(proc)
        _end(router)
        for e in (emu, emu2):
            if e is not None:
                e.close()
    row = _row(out)
    assert row["dead_nodes"] == [] and row["nodes_left"] == {}
    (back,) = row["rejoined"]
    assert back["node"] == 2 and "battery at 6000 mV" in back["reason"]
    assert 0 < back["left_t"] < back["back_t"] < 64
    assert not row["complete"] and any("node 2 left at" in w for w in row["incomplete"])
    assert "replay" not in row["rejected"], row["rejected"]
    detail = {r["robot"]: r for r in row["robots_detail"]}
    assert sorted(detail) == [0, 1, 2] and detail[2]["test"] is not None
    # Its second life only, on the run's clock: fewer iterations, the first after its return.
    assert 0 < len(detail[2]["curve"]) < 64 - back["back_t"] + 2
    firsts = [e for e in _events(out) if e["robot"] == 2]
    assert firsts and firsts[0]["iteration"] > back["back_t"] - 1, firsts[:1]


@pytest.mark.serial  # liveness under load: issue 21, point 9
def test_robots_learn_on_without_the_router_and_share_again_when_it_is_back(tmp_path, marker):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": "ab" * 32}
    router = cli("router", "--listen", "tcp/127.0.0.1:0", env=env)
    loc = router.stdout.readline().split()[-1]
    out = tmp_path / "o"
    period = 0.25
    launcher = cli(
        "learn",
        "--backend",
        "zenoh",
        "--connect",
        loc,
        "--robots",
        "2",
        "--body",
        "emulated-nxt",
        "--time-scale",
        "10",
        "--sharing",
        "bcast",
        "--scenario",
        "s1",
        "--iterations",
        "100",
        "--period",
        str(period),
        *SHORT,
        *FAST,
        "--out",
        str(out),
        env=env,
    )
    try:
        time.sleep(6.0)  # launched and learning
        _end(router)
        t_down = time.time()
        time.sleep(12.0)  # longer than a node waits for a controller it cannot see
        router = cli("router", "--listen", loc, env=env)  # the same address again
        assert router.stdout.readline().startswith("tartarus router: listening on")
        t_up = time.time()
        _, err = launcher.communicate(timeout=180)
        assert launcher.returncode == 0, err
    finally:
        _end(launcher)
        _end(router)
    row = _row(out)
    assert row["dead_nodes"] == [] and row["reports_missing"] == []
    assert row["evaluations"] == 2 * 100
    # Event times are in iterations of the run's clock, which started at row["started"].
    down = ((t_down - row["started"]) / period, (t_up - row["started"]) / period)
    recs = [e for e in _events(out) if e["robot"] == 0]
    assert sum(down[0] < e["t"] < down[1] for e in recs) >= 20, "no learning while away"
    at_up = max((e["received"] for e in recs if e["t"] <= down[1]), default=0)
    assert any(e["received"] > at_up for e in recs if e["t"] > down[1] + 2), (
        "no antibodies arrived after the router came back"
    )


# --- agreement with the sim backend ---------------------------------------------------------


def _agrees(values, reference):
    """The mean of `values` is within four standard errors of the mean of `reference`.

    The standard error is that of a difference of means, with the reference's spread: a
    zenoh run is not bit-identical to a sim run (timing decides who hears what), so the
    check is of the distribution. Eight sim runs spanned 0.40-0.51 in reward where forty
    span 0.34-0.65, so a range of a few runs is no reference (CI once failed on 0.61).
    """
    spread = stdev(reference) * (1 / len(values) + 1 / len(reference)) ** 0.5
    return abs(fmean(values) - fmean(reference)) <= 4 * spread


def test_the_agreement_check_fails_on_results_outside_the_spread():
    reference = [0.34, 0.41, 0.44, 0.46, 0.50, 0.52, 0.55, 0.65]
    assert _agrees([0.61, 0.47], reference)
    assert not _agrees([0.80, 0.85], reference)  # a different learner
    assert not _agrees([4.0, 4.1], [5.0, 5.1, 5.2, 4.9, 5.0, 5.1])


def test_zenoh_robot_swarms_agree_with_sim_robot_swarms(tmp_path, marker):
    _, env = marker
    flags = ["--robots", "10", "--scenario", "s1", "--iterations", "50", "--quiet"]
    flags += ["--test-steps", "300", "--test-episodes", "1", "--ipkts", "2"]
    for sharing in ("bcast", "ipkt"):
        runs = {}
        for backend, n in (("sim", 24), ("zenoh", 2)):
            out = tmp_path / f"{sharing}-{backend}"
            proc = cli(
                "learn", "--backend", backend, "--sharing", sharing, "--runs", str(n),
                *flags, "--out", str(out), env=env,
            )  # fmt: skip
            _, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, err
            runs[backend] = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
        sim, zen = runs["sim"], runs["zenoh"]
        assert all(r["backend"] == "zenoh" and r["dead_nodes"] == [] for r in zen)
        assert set(sim[0]) == set(zen[0])  # one schema
        for measure in (lambda r: r["antibodies"], lambda r: r["test"]["on"]["reward"]):
            assert _agrees([measure(r) for r in zen], [measure(r) for r in sim]), sharing
