"""Replays (analysis/scenes.py, `tartarus replay`): a traced run becomes an animation to watch."""

import json
import re
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from tartarus_py.analysis import scenes as replay_mod
from tartarus_py.cli import main

SMALL = ["--nodes", "16", "--runs", "1", "--ipkts", "3", "--quiet", "--jobs", "1", "--trace"]


@pytest.fixture(scope="module")
def traced(tmp_path_factory):
    out = tmp_path_factory.mktemp("traced")
    assert main(["emulate", "--out", str(out), *SMALL]) == 0
    return out


def _scene(page: str) -> dict:
    m = re.search(r'<script id="scene" type="application/json">(.*?)</script>', page, re.S)
    return json.loads(m.group(1))


def test_the_runs_of_a_traced_folder_are_listed_and_each_names_its_trace(traced, capsys):
    assert main(["replay", str(traced)]) == 0
    out = capsys.readouterr().out
    assert "0: N=16 bcast, run 0" in out and "1: N=16 ipkt 3 iPkts, run 0" in out
    rows = [json.loads(line) for line in (traced / "runs.jsonl").read_text().splitlines()]
    assert [r["trace"] for r in rows] == ["traces/16-bcast-0-0.npz", "traces/16-ipkt-3-0.npz"]
    assert "trace = true" in (traced / "config.toml").read_text()


def test_the_html_replay_shows_ipkts_moving_and_the_solved_share_growing(traced, tmp_path):
    page = tmp_path / "r.html"
    assert main(["replay", str(traced), "--run", "1", "--out", str(page), "--frames", "50"]) == 0
    text = page.read_text()
    assert "<script src" not in text and "http" not in text.replace(
        "http://www.w3.org/2000/svg", ""
    )  # self-contained: nothing fetched
    sc = _scene(text)
    assert sc["kind"] == "swarm" and sc["nodes"] == 16 and sc["ipkts"] == [0, 1, 2]
    frames = sc["frames"]
    assert len(frames) == 50
    hosts = {json.dumps(f["at"], sort_keys=True) for f in frames}
    assert len(hosts) > 5  # iPkts are seen on many hosts over the run
    assert any(f["fly"] for f in frames)
    assert any(f["bcast"] for f in frames)  # the hosts' hellos are broadcasts
    solved = [f["solved"].count("1") for f in frames]
    assert solved[0] < solved[-1]
    assert len({f["e"] for f in frames}) > 2  # the edges change with the epochs


def test_a_gif_has_one_frame_per_step_and_its_frames_differ(traced, tmp_path):
    gif = tmp_path / "r.gif"
    assert main(["replay", str(traced), "--run", "1", "--out", str(gif), "--frames", "12"]) == 0
    im = Image.open(gif)
    assert im.n_frames == 12
    im.seek(0)
    first = np.asarray(im.convert("RGB"))
    im.seek(11)
    assert (np.asarray(im.convert("RGB")) != first).any()


@pytest.mark.skipif(not shutil.which("ffmpeg"), reason="ffmpeg is not installed here")
def test_an_mp4_is_written_where_ffmpeg_is_installed(traced, tmp_path, capsys):
    assert main(["replay", str(traced), "--run", "0", "--frames", "10"]) == 0
    assert "replay-0.mp4" in capsys.readouterr().out
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-show_entries", "stream=nb_read_frames",
         "-of", "csv=p=0", str(traced / "replay-0.mp4")],
        capture_output=True, text=True, timeout=60, check=True,
    )  # fmt: skip
    assert probe.stdout.strip() == "10"


def test_without_ffmpeg_the_default_is_a_gif_and_an_mp4_is_refused(traced, tmp_path, monkeypatch,
                                                                   capsys):  # fmt: skip
    monkeypatch.setattr(replay_mod.shutil, "which", lambda name: None)
    assert replay_mod.default_suffix() == ".gif"
    assert main(["replay", str(traced), "--run", "0", "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs ffmpeg" in err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--run", "7"], "--run 7: .* holds runs 0..1"),
        (["--run", "-1"], r"--run: -1 is out of range \(must be >= 0\)"),
        (["--run", "0", "--out", "x.avi"], "choose a .mp4, .gif or .html"),
        (["--run", "0", "--frames", "1"], r"--frames: 1 is out of range \(must be >= 2\)"),
        (["--run", "0", "--fps", "x"], "--fps: expected a whole number, got 'x'"),
        (["--run", "0", "--out", "no/such/dir/x.html"], "the folder 'no/such/dir' does not exist"),
        (["--run", "1", "--robot", "0", "--out", "x.html"], None),
    ],
)
def test_bad_replay_input_is_one_line_and_status_2(traced, tmp_path, args, message, capsys,
                                                   monkeypatch):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    code = main(["replay", str(traced), *args])
    err = capsys.readouterr().err
    if message is None:
        assert code == 0  # --robot means nothing for an emulation: it is ignored
        return
    assert code == 2 and err.count("\n") == 1 and re.search(message, err), err


def test_a_folder_without_traces_or_with_a_foreign_trace_is_refused(traced, tmp_path, capsys):
    plain = tmp_path / "plain"
    assert main(["emulate", "--out", str(plain), *SMALL[:-1]]) == 0
    assert main(["replay", str(plain), "--run", "0"]) == 2
    assert "has no trace: make its results with --trace" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "nowhere"), "--run", "0"]) == 2
    assert "runs.jsonl' does not exist" in capsys.readouterr().err
    # a trace written by a later format version
    copy = tmp_path / "copy"
    shutil.copytree(traced, copy)
    trace = copy / "traces" / "16-bcast-0-0.npz"
    with np.load(trace) as z:
        arrays = dict(z)
    meta = json.loads(arrays["meta"].tobytes())
    arrays["meta"] = np.frombuffer(json.dumps({**meta, "version": 2}).encode(), dtype=np.uint8)
    np.savez(trace, **arrays)
    assert main(["replay", str(copy), "--run", "0", "--out", str(tmp_path / "a.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "format version 2" in err
    assert not (tmp_path / "a.html").exists()


def test_a_learning_run_replays_its_robot_in_the_arena(tmp_path, capsys):
    out = tmp_path / "learn"
    args = ["learn", "--scenario", "s2", "--robots", "2", "--iterations", "12", "--runs", "1"]
    assert main([*args, "--trace", "--quiet", "--out", str(out)]) == 0
    row = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    from tartarus_py.results.tracefile import read_trace

    t = read_trace(out / row["trace"])
    steps = {d["robot"]: d["steps"] for d in row["robots_detail"]}
    for robot, n in steps.items():
        assert (t.cols["pose_node"] == robot).sum() == n  # a pose per control step
    first = t.cols["puck_step"][t.cols["puck_node"] == 0]
    assert (first == 0).sum() >= 8  # every puck at the first step (S2 has 8-12)
    page = tmp_path / "arena.html"
    assert main(["replay", str(out), "--run", "0", "--robot", "1", "--out", str(page),
                 "--frames", "30"]) == 0  # fmt: skip
    sc = _scene(page.read_text())
    assert sc["kind"] == "arena" and len(sc["frames"]) == 30
    assert len({(f["x"], f["y"]) for f in sc["frames"]}) > 10  # the robot moves
    assert all(f["ab"] >= 1 for f in sc["frames"])  # the immune learner: an antibody in control
    capsys.readouterr()
    assert main(["replay", str(out), "--run", "0", "--robot", "5", "--out", str(page)]) == 2
    assert "robot 5 has no poses" in capsys.readouterr().err
