"""`tartarus emulate` and `tartarus plot` as a user runs them."""

import json
import os
import signal
import time

import pytest
from conftest import cli, ctrl_c_after_rows, marked_env, marked_processes

from tartarus_py.cli import main
from tartarus_py.experiments.rows import comparable

SMALL = ["--nodes", "12", "--runs", "2", "--ipkts", "1,3", "--quiet", "--jobs", "1"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--nodes", "0"], "--nodes: 0 is out of range"),
        (["--nodes", "-3"], "--nodes: -3 is out of range"),
        (["--nodes", "abc"], "--nodes: expected a whole number, got 'abc'"),
        (["--runs", "0"], "--runs: 0 is out of range"),
        (["--schemes", "gossip"], "--schemes: unknown value 'gossip'"),
        (["--policy", "greedy"], "--policy: unknown value 'greedy'"),
        (["--ipkts", "200%"], "--ipkts: '200%' must be a percentage"),
        (["--counting", "tcp"], "--counting: unknown value 'tcp'"),
        (["--frobnicate", "1"], "unrecognized arguments: --frobnicate"),
    ],
)
def test_bad_flags_exit_2_with_one_line(args, message, capsys, tmp_path):
    assert main(["emulate", "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("tartarus: error:")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("nodes = [20,", "is not valid TOML"),
        ("nodes = [20]\ncolour = 'red'\n", "unknown key 'colour'"),
        ("runs = 'many'\n", "--runs: expected a whole number"),
    ],
)
def test_bad_config_files_exit_2(text, message, capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    assert main(["emulate", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_unwritable_out(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["emulate", *SMALL, "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not writable" in err


def test_config_file_and_flags_override_it(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        'nodes = [12]\nruns = 1\nschemes = ["ipkt"]\nipkts = ["2"]\n'
        'rewire-every = 2.5\npolicy = "random"\n'
    )
    out = tmp_path / "o"
    assert (
        main(
            [
                "emulate",
                "--config",
                str(cfg),
                "--runs",
                "2",
                "--quiet",
                "--jobs",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == 2
    assert {r["policy"] for r in rows} == {"random"} and {r["rewire_every"] for r in rows} == {2.5}
    written = (out / "config.toml").read_text()
    assert "runs = 2" in written and 'policy = "random"' in written


def test_config_toml_says_which_machine_wrote_it_and_another_machine_resumes(tmp_path):
    import tomllib

    import numpy as np

    out = tmp_path / "o"
    assert main(["emulate", *SMALL, "--out", str(out)]) == 0
    env = tomllib.loads((out / "config.toml").read_text())["environment"]
    assert env["numpy"] == np.__version__ and env["blas"] and env["python"] and env["libc"]
    # Another machine's versions: rows do not depend on them, so the folder resumes.
    text = (out / "config.toml").read_text().replace(f'numpy = "{np.__version__}"', 'numpy = "0"')
    (out / "config.toml").write_text(text)
    assert main(["emulate", *SMALL, "--out", str(out)]) == 0
    # and a results folder's config.toml is a config file like any other
    again = tmp_path / "again"
    assert main(["emulate", "--config", str(out / "config.toml"), "--out", str(again)]) == 0
    assert (again / "runs.jsonl").read_text() and "[environment]" in (
        again / "config.toml"
    ).read_text()


def test_outputs_and_summary(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["emulate", *SMALL, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "γ_avg ± sd" in printed and "b-cast" in printed and "iPkt-3" in printed
    for name in ("config.toml", "runs.jsonl", "summary.csv", "figure.png", "figure.svg"):
        assert (out / name).stat().st_size > 0
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == 2 * 3
    must = {
        "nodes",
        "scheme",
        "ipkts",
        "run",
        "seed",
        "backend",
        "gamma",
        "eta",
        "censored",
        "t_first",
        "t90",
        "sends",
        "receives",
        "bytes",
        "energy_j",
        "wall_s",
        "curve",
        "iterations",
        "rewire_every",
        "max_degree",
        "counting",
        "policy",
        "tolerance",
    }
    assert all(must <= set(r) for r in rows)
    (out / "figure.png").unlink()
    assert main(["plot", str(out)]) == 0
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_of_a_missing_folder(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_plot_draws_the_scaling_figure_and_one_figure_where_asked(tmp_path, capsys):
    out = tmp_path / "o"
    args = ["--nodes", "8,10", "--runs", "2", "--iterations", "40", "--quiet", "--jobs", "1"]
    assert main(["emulate", *args, "--out", str(out)]) == 0
    assert main(["plot", str(out), "--kind", "scaling", "--metric", "gamma,energy"]) == 0
    assert (out / "scaling.png").read_bytes()[:4] == b"\x89PNG"
    drawn = (out / "scaling.csv").read_text()
    assert "iPkt 5%" in drawn and "energy" in drawn and "eta" not in drawn  # the config's specs
    assert main(["plot", str(out), "--out", str(tmp_path / "bars.pdf")]) == 0
    assert (tmp_path / "bars.pdf").read_bytes()[:4] == b"%PDF"
    assert main(["plot", str(out), "--kind", "scaling", "--by", "policy",
                 "--out", str(tmp_path / "s.svg")]) == 0  # fmt: skip
    assert "conscientious" in (tmp_path / "s.svg").read_text()
    capsys.readouterr()
    for bad, message in (
        (["--kind", "pie"], "--kind: unknown value 'pie'"),
        (["--kind", "scaling", "--metric", "gama"], "--metric: unknown value 'gama'"),
        (["--kind", "scaling", "--by", "colour"], "--by: unknown value 'colour'"),
        (["--out", str(tmp_path / "x.gif")], "name a .png, .svg or .pdf file"),
        (["--metric", "gamma"], "--metric and --by are for --kind scaling"),
    ):
        assert main(["plot", str(out), *bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "x.gif").exists()
    # Its .csv would replace the folder's own summary.csv: refused.
    assert main(["plot", str(out), "--kind", "scaling", "--out", str(out / "summary.png")]) == 2
    assert "would replace summary.csv" in capsys.readouterr().err
    # Only --ipkts of config.toml is read: a policy this process does not know is no error.
    cfg = out / "config.toml"
    cfg.write_text(cfg.read_text().replace('policy = "conscientious"', 'policy = "mine"'))
    assert main(["plot", str(out), "--kind", "scaling"]) == 0
    assert "iPkt 5%" in (out / "scaling.csv").read_text()


def test_resume_refuses_a_different_sweep_and_keeps_the_results(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["emulate", *SMALL, "--out", str(out)]) == 0
    before = (out / "runs.jsonl").read_bytes()
    assert main(["emulate", *SMALL, "--tolerance", "0.2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "holds a different sweep" in err and "tolerance" in err
    assert (out / "runs.jsonl").read_bytes() == before


@pytest.mark.slow
def test_same_command_same_results_for_any_jobs(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["emulate", *SMALL, "--out", str(a)]) == 0
    proc = cli("emulate", *SMALL, "--jobs", "2", "--out", str(b))  # the later --jobs wins
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err

    def metrics(path):
        rows = [json.loads(line) for line in (path / "runs.jsonl").read_text().splitlines()]
        return [comparable(r) for r in rows]

    assert metrics(a) == metrics(b)


LONG = ["emulate", "--nodes", "60", "--runs", "40", "--ipkts", "10%", "--jobs", "2", "--quiet"]


@pytest.mark.slow
def test_ctrl_c_leaves_complete_lines_and_the_same_command_resumes(tmp_path):
    out = tmp_path / "o"
    marker, env = marked_env()
    args = [*LONG, "--out", str(out)]
    proc = cli(*args, env=env, start_new_session=True)
    runs = out / "runs.jsonl"
    err = ctrl_c_after_rows(proc, runs, 3, wait=60, end=15)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "resume" in err
    data = runs.read_bytes()
    assert data.endswith(b"\n")
    first = [json.loads(line) for line in data.splitlines()]
    assert 3 <= len(first) < 80  # interrupted mid-sweep
    deadline = time.monotonic() + 5
    while marked_processes(marker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert marked_processes(marker) == [], "workers survived Ctrl-C"

    again = cli(*args, env=env)
    _, err = again.communicate(timeout=120)
    assert again.returncode == 0, err
    rows = [json.loads(line) for line in runs.read_text().splitlines()]
    keys = [(r["nodes"], r["scheme"], r["ipkts"], r["run"]) for r in rows]
    assert len(keys) == len(set(keys)) == 80
    assert rows[: len(first)] == first  # what was written is kept, not recomputed
    assert marked_processes(marker) == []


def _ppid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


@pytest.mark.slow
def test_a_killed_worker_is_reported_in_one_line_and_finished_runs_are_kept(tmp_path):
    out = tmp_path / "o"
    marker, env = marked_env()
    proc = cli(*LONG, "--out", str(out), env=env)
    runs = out / "runs.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (runs.exists() and runs.read_bytes()):
        time.sleep(0.05)
    # Workers are the grandchildren (children of the forkserver, itself a child of the CLI).
    workers = [p for p in marked_processes(marker) if p != proc.pid and _ppid(p) != proc.pid]
    assert workers
    os.kill(workers[0], signal.SIGKILL)
    try:
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 1, err
    assert err.count("\n") == 1 and "worker process died (signal 9)" in err
    assert runs.read_bytes().endswith(b"\n") and runs.read_bytes().count(b"\n") >= 1
    deadline = time.monotonic() + 5
    while marked_processes(marker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert marked_processes(marker) == []


@pytest.mark.parametrize(
    "args, message",
    [
        (["--body", "nxt"], "tartarus node needs --connect ENDPOINT"),
        (["--connect", "tcp/127.0.0.1:1", "--nxt-device", "/dev/x"], "is for --body nxt"),
        (["--connect", "tcp/127.0.0.1:1", "--run", "a/b"], "is not a run id"),
        (["--connect", "tcp/127.0.0.1:1", "--id", "-4"], "--id: -4 is out of range"),
        (["--connect", "tcp/127.0.0.1:1"], "a node needs the swarm key"),
        # its body flags are `tartarus learn`'s, checked by the same definitions
        (["--connect", "tcp/127.0.0.1:1", "--body", "hovercraft"], "--body: unknown value"),
        (["--connect", "tcp/127.0.0.1:1", "--time-scale", "0"], "--time-scale: 0.0 is out of"),
        (["--connect", "tcp/127.0.0.1:1", "--nxt-speed", "300"], "--nxt-speed is for --body nxt"),
        (["--connect", "tcp/127.0.0.1:1", "--body", "emulated-nxt"], "a node that joins drives"),
    ],
)
def test_bad_node_flags_exit_2_with_one_line(args, message, capsys, monkeypatch):
    monkeypatch.delenv("TARTARUS_SWARM_KEY", raising=False)
    assert main(["node", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_a_node_offers_the_bodies_learn_offers_plugins_included(monkeypatch):
    import argparse

    from tartarus_py.cli import build_parser, node
    from tartarus_py.core import plugins

    real = plugins.names
    monkeypatch.setattr(
        plugins, "names", lambda kind: ("hover",) if kind == "bodies" else real(kind)
    )
    text = build_parser()._subparsers._group_actions[0].choices["node"].format_help()
    assert "here: sim, emulated-nxt, nxt, hover" in " ".join(text.split())
    # a body plugin's name passes the node's checks (it only offered sim and nxt before)
    assert node._body(argparse.Namespace(body="hover")).body == "hover"
