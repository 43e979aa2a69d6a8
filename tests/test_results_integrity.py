"""Results never count a broken run (tartarus_py/experiments/rows.py `completeness`,
experiments/sweep.py, results/store.py): rows say whether a run completed as planned, resume
makes the others again, summaries leave them out and say so; a folder without config.toml, a
second sweep on the same --out, a hand-edited line and a full disk are one line each, and
nothing written is lost."""

import json
import os
import subprocess

import pytest
from conftest import cli

from tartarus_py.core.record import NodeReport, RunRecord
from tartarus_py.experiments.rows import REFUSED_BOUND, comparable, completeness
from tartarus_py.experiments.sweep import locked

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

ARGS = ["--nodes", "10", "--schemes", "ipkt", "--ipkts", "2", "--runs", "3", "--quiet"]


def _report(i, lag=0.0):
    return NodeReport(i, {}, 0, 0, 0, 0, {}, lag=lag)


def _record(**kw):
    reports = {i: _report(i) for i in range(4)}
    base = {"backend": "zenoh", "nodes": 4, "kinds": (), "reports": reports, "curve": []}
    return RunRecord(**{**base, "end_time": 10.0, "epochs": 1, "solved_final": 0, **kw})


class P:
    rewire_every = 5.0


def test_a_run_with_dead_nodes_lost_ipkts_or_refused_frames_is_not_complete():
    assert completeness(_record(), 100, {}, P) == {"complete": True, "incomplete": []}
    dead = _record(dead_nodes=[3], reports={i: _report(i) for i in range(3)}, ipkts_lost=1)
    c = completeness(dead, 100, {}, P)
    assert not c["complete"]
    assert c["incomplete"] == ["1 dead nodes", "1 reports missing", "1 iPkts lost"]
    # the overloaded run of issue 11: 20,873 frames refused as late, 890 received
    assert completeness(_record(), 890, {"epoch": 20873}, P)["incomplete"] == [
        "20873 frames lost of 21763"
    ]
    within = int(REFUSED_BOUND * 1000)
    assert completeness(_record(), 1000 - within, {"epoch": within}, P)["complete"]
    # an attacker's forged frames are refused and counted, and the run itself is whole
    assert completeness(_record(), 100, {"mac": 5000, "schema": 70}, P)["complete"]
    late = _record(reports={i: _report(i, lag=6.0 * (i == 2)) for i in range(4)})
    assert completeness(late, 100, {}, P)["incomplete"] == ["nodes 6 iterations behind the clock"]


def test_a_node_that_came_back_makes_a_row_that_says_so_and_is_not_complete():
    """Issue 22: a robot that lost its brick and rejoined is in the row with its second life
    only; the row says when it left and came back, and is not complete. The counter checks,
    which its first life's uncounted frames would trip, are not what says so."""
    back = {"node": 2, "left_t": 12.04, "back_t": 19.5, "reason": "the brick stopped answering"}
    # Each node heard one frame more than the reports' senders sent: node 2's first life's.
    heard = {i: NodeReport(i, {"m": [1, 4, 10, 40]}, 0, 0, 0, 0, {}) for i in range(4)}
    c = completeness(_record(rejoined=[back], reports=heard, kinds=("m",)), 100, {}, P)
    assert c["incomplete"] == [
        "node 2 left at 12.0 and came back at 19.5 (the brick stopped answering)"
    ]
    without = completeness(_record(reports=heard, kinds=("m",)), 100, {}, P)["incomplete"]
    assert len(without) == 4 and "counts more m received" in without[0]


def test_a_sim_row_says_it_completed(tmp_path):
    out = tmp_path / "out"
    proc = cli("emulate", *ARGS, "--out", str(out))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    rows = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert all(r["complete"] is True and r["incomplete"] == [] for r in rows)


def _sweep(out, *extra):
    proc = cli("emulate", *ARGS, *extra, "--out", str(out))
    stdout, err = proc.communicate(timeout=120)
    return proc.returncode, stdout, err


def test_resume_makes_an_incomplete_run_again_and_summaries_leave_such_runs_out(tmp_path):
    out = tmp_path / "out"
    assert _sweep(out)[0] == 0
    lines = (out / "runs.jsonl").read_text().splitlines()
    original = json.loads(lines[1])
    broken = original | {"complete": False, "incomplete": ["2 dead nodes"]}
    lines[1] = json.dumps(broken)
    (out / "runs.jsonl").write_text("\n".join(lines) + "\n")

    proc = cli("plot", str(out))  # the summary of the folder as it is: 2 complete runs
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0 and "1 of 3 runs did not complete as planned" in err
    assert "2 dead nodes" in err
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[1].split(",")[summary[0].split(",").index("runs")] == "2"

    code, _, err = _sweep(out)  # resume: run 1 is made again
    assert code == 0 and "did not complete" not in err
    rows = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == 4 and [r["run"] for r in rows] == [0, 1, 2, 1]  # nothing is lost
    assert rows[1] == broken  # the old row is kept as it was
    assert rows[3]["complete"] and comparable(rows[3]) == comparable(original)  # same seed


def test_a_folder_with_runs_but_no_config_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.jsonl").write_text("")
    code, _, err = _sweep(out)
    assert code == 2 and "no config.toml" in err and err.count("\n") == 1
    assert (out / "runs.jsonl").read_text() == "" and not (out / "config.toml").exists()


def test_a_second_sweep_on_the_same_out_is_refused(tmp_path):
    out = tmp_path / "out"
    assert _sweep(out)[0] == 0
    before = (out / "runs.jsonl").read_bytes()
    with locked(out):  # another sweep is writing here
        code, _, err = _sweep(out, "--runs", "4")
    assert code == 2 and "being written by another sweep" in err and err.count("\n") == 1
    assert (out / "runs.jsonl").read_bytes() == before
    assert _sweep(out, "--runs", "4")[0] == 0  # the lock went with its holder


def test_a_hand_edited_line_is_one_line_naming_it(tmp_path):
    out = tmp_path / "out"
    assert _sweep(out)[0] == 0
    lines = (out / "runs.jsonl").read_text().splitlines()
    lines.insert(1, '{"nodes": 10, "oops"')
    text = "\n".join(lines) + "\n"
    (out / "runs.jsonl").write_text(text)
    for proc in (cli("emulate", *ARGS, "--out", str(out)), cli("plot", str(out))):
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 2 and "line 2 is not a results row" in err, err
        assert err.count("\n") == 1
    assert (out / "runs.jsonl").read_text() == text


@pytest.fixture
def small_disk(tmp_path):
    """A 96 kB tmpfs of the test's own (skipped where this user cannot mount one)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(mnt)], capture_output=True
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.decode().strip()[:80]}")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


def test_a_full_disk_is_one_line_and_no_row_is_written_twice(small_disk):
    out = small_disk / "out"
    args = ["--nodes", "40", "--schemes", "bcast", "--runs", "40", "--quiet", "--jobs", "1"]
    proc = cli("emulate", *args, "--out", str(out))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, err
    assert "No space left on device" in err and err.count("\n") == 1, err
    rows = [
        json.loads(x)
        for x in (out / "runs.jsonl").read_bytes().splitlines(True)
        if x.endswith(b"\n")
    ]
    runs = [r["run"] for r in rows]
    assert runs and len(runs) == len(set(runs))  # whole rows, none twice
    assert os.path.exists(out / "config.toml")
