"""`tartarus watch`: a live dashboard of a real zenoh run, read in headless Chromium.

The run, its router and the dashboard are real processes on loopback (ports chosen by the
system); the page is rendered by Debian's Chromium (.ci/run installs it), and the test reads
the rendered DOM and screenshots. The snapshots' schema and the dashboard's state are tested
without a network too.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import msgspec
import numpy as np
import pytest
from conftest import cli
from PIL import Image
from test_zenoh import router, secure_files

from tartarus_py.analysis.dashboard import Dashboard
from tartarus_py.backends.zenoh.session import client_config, open_session
from tartarus_py.backends.zenoh.watch import Snapshot, decode
from tartarus_py.config import ZenohSettings

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _snap(**kw) -> dict:
    base = dict(run="r1", label="n4-ipkt1-r0", nodes=4, cap=100, t=0.0, phase="running",
                epoch=0, adj=[[1], [0], [], []], solved=[], ipkts=[(0, 1)], sends=0,
                alive=[0, 1, 2, 3], dead=[], hung=[])  # fmt: skip
    return {**base, **kw}


def test_the_dashboard_keeps_the_curve_the_rate_and_the_moves_of_each_ipkt():
    d = Dashboard()
    assert d.state()["run"] == "" and "waiting" in d.state()["note"]
    d.feed(_snap(t=1.0, sends=10), at=100.0)
    d.feed(_snap(t=6.0, sends=60, solved=[0, 2], ipkts=[(0, 0)]), at=100.5)
    s = d.state()
    assert s["curve"] == [[1.0, 0.0], [6.0, 0.5]]
    assert s["rates"] == [[6.0, 100.0]]  # 50 messages in half a second
    assert s["frame"]["fly"] == [[0, 1, 0]] and s["frame"]["at"] == {"0": 0}
    assert s["frame"]["solved"] == "1010" and s["scene"]["epochs"] == [[[0, 1]]]
    assert s["progress"] == pytest.approx(0.06)
    # between two hosts an iPkt is in no status: shown where it was, hollow; gone with its host
    d.feed(_snap(t=7.0, sends=70, ipkts=[]), at=101.0)
    assert d.state()["frame"]["at"] == {"0": 0} and d.state()["frame"]["moving"] == [0]
    d.feed(_snap(t=8.0, sends=80, ipkts=[], dead=[0]), at=101.5)
    assert d.state()["frame"]["at"] == {} and d.state()["scene"]["ipkts"] == []
    only = Dashboard(run="other")
    only.feed(_snap(), at=1.0)
    assert only.state()["run"] == "" and "other" in only.state()["note"]


@pytest.mark.parametrize(
    "change",
    [
        {"phase": "exploding"},
        {"solved": [9]},
        {"ipkts": [(0, 4)]},
        {"adj": [[1]]},
        {"nodes": 0},
        {"evil": 1},
    ],
)
def test_a_malformed_snapshot_is_refused(change):
    good = msgspec.json.encode(_snap())
    assert decode(good) == msgspec.json.decode(good, type=Snapshot)
    with pytest.raises(ValueError):
        decode(json.dumps(_snap(**change)).encode())
    with pytest.raises(ValueError):
        decode(b"\x80\x04pickle")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_router_is_one_line_and_status_2(marker):
    _, env = marker
    proc = cli("watch", "--connect", f"tcp/127.0.0.1:{_free_port()}", "--http-port", "0", env=env)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.count("\n") == 1 and "tartarus: error:" in err, err
    assert out == ""


def _browser(url: str, *what: str, env: dict | None = None, budget_ms: int = 1500) -> str:
    """Headless Chromium on `url`: its stdout (--dump-dom). Chromium and its helpers (zygote,
    renderer, crashpad) run in a session of their own, killed as a group when it ends."""
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.Popen(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--disable-crash-reporter", f"--user-data-dir={profile}",
             "--window-size=1100,760", f"--virtual-time-budget={budget_ms}", *what, url],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
            start_new_session=True,
        )  # fmt: skip
        try:
            out, err = proc.communicate(timeout=90)
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    assert proc.returncode == 0, err[-2000:]
    return out


def _end(proc: subprocess.Popen, timeout: float) -> str:
    """SIGTERM, then SIGKILL if it does not end in time; its stderr."""
    proc.terminate()
    try:
        return proc.communicate(timeout=timeout)[1]
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.communicate(timeout=10)[1]


def _state(url: str) -> dict:
    with urllib.request.urlopen(url + "state", timeout=5) as r:
        return json.load(r)


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (.ci/run installs it)")
def test_a_live_run_is_shown_in_the_browser_and_its_ipkts_move(tmp_path, marker):
    _, env = marker
    users, master = secure_files(tmp_path)
    secure = ["--user", "controller", "--node-password-file", str(master), "--acl", "on"]
    with router(env, "tcp/127.0.0.1:0", "--users-file", str(users), "--node-accounts", "24",
                *secure) as loc:  # fmt: skip
        run = cli(
            "emulate",
            "--backend",
            "zenoh",
            "--quiet",
            "--out",
            str(tmp_path / "o"),
            "--connect",
            loc,
            "--password",
            "cpw",
            *secure,
            "--nodes",
            "24",
            "--runs",
            "1",
            "--schemes",
            "ipkt",
            "--ipkts",
            "4",
            "--until",
            "cap",
            "--iterations",
            "2000",
            "--period",
            "0.05",
            env=env,
        )  # fmt: skip (ended by the test)
        watch = cli("watch", "--connect", loc, "--user", "watcher", "--password", "wpw",
                    "--http-port", "0", env=env)  # fmt: skip
        try:
            line = watch.stdout.readline()
            m = re.match(r"tartarus watch: (http://127\.0\.0\.1:\d+/) ", line)
            assert m, line + watch.stderr.read()
            url = m.group(1)
            deadline = time.monotonic() + 60
            while _state(url).get("phase") != "running":
                assert time.monotonic() < deadline and run.poll() is None, "no run seen"
                time.sleep(0.2)
            # The observer account may listen, never publish: a snapshot of a made-up run put
            # with it never reaches the dashboard (the router drops it); put with the
            # controller's account, the same snapshot does.
            z = ZenohSettings()
            for user, password, run_id in (("watcher", "wpw", "forged-run"),
                                           ("controller", "cpw", "controller-run")):  # fmt: skip
                conf = client_config(z, loc, user=user, password=password)
                with open_session(conf, joining=loc) as session:
                    snap = msgspec.json.encode(Snapshot(**_snap(run=run_id, nodes=24, adj=[])))
                    for _ in range(5):
                        session.put(f"tartarus/{run_id}/watch", snap)
                        time.sleep(0.05)
            doms, shots, phases = [], [], []
            for k in range(2):
                phases.append(_state(url)["phase"])
                doms.append(_browser(url, "--dump-dom", env=env))
                shot = tmp_path / f"shot{k}.png"
                _browser(url, f"--screenshot={shot}", env=env)
                shots.append(np.asarray(Image.open(shot).convert("L")))
                time.sleep(1.5)
            final = _state(url)
            assert "controller-run" in final["runs"] and "forged-run" not in final["runs"]
            assert final["run"] not in ("controller-run", "forged-run")  # it stays on the run
            assert phases == ["running", "running"] and final["phase"] == "running"
            assert final["rejected"] == 0
        finally:
            err = _end(watch, 20)
            _end(run, 60)
        assert watch.returncode == 0, err
    assert all('<span class="key">' in d and "iPkt 3</span>" in d for d in doms)  # its key
    nodes = [re.findall(r'class="node" data-node="(\d+)"', d) for d in doms]
    assert [sorted(map(int, n)) for n in nodes] == [list(range(24))] * 2  # every node shown
    found = [re.findall(r'class="ipkt" data-ipkt="(\d+)" data-node="(\d+)"', d) for d in doms]
    ipkts = [dict(f) for f in found]
    assert [sorted(p) for p in ipkts] == [["0", "1", "2", "3"]] * 2, found  # each iPkt shown
    assert ipkts[0] != ipkts[1], ipkts  # ... and they moved between the two looks
    ts = [float(re.search(r'data-t="([\d.]+)"', d).group(1)) for d in doms]
    assert ts[1] > ts[0]  # the run's clock moves on the page
    for s in shots:
        assert s.std() > 10  # a drawn page, not a blank one
    assert (shots[0] != shots[1]).mean() > 0.001  # the picture changes as the run goes


def test_the_readmes_watched_run_serves_its_page_and_another_terminal_watches_it(tmp_path, marker):
    """The README's `--watch` line as written (only `--watch 0`: a free port, and --out):
    the launcher serves the page, prints a `tartarus watch` command with an observer account
    of its own router, that command shows the same run, and the observer cannot publish."""
    import shlex

    _, env = marker
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    (line,) = [
        ln for ln in readme.splitlines() if ln.startswith("tartarus emulate") and "--watch" in ln
    ]
    args = shlex.split(line.split("#", 1)[0])[1:]
    assert args[-1] == "--watch"
    sweep = cli(*args, "0", "--quiet", "--out", str(tmp_path / "o"), env=env)
    watch = None
    try:
        said = [sweep.stderr.readline(), sweep.stderr.readline()]
        page = re.match(
            r"tartarus: the live page of these runs: (http://127\.0\.0\.1:\d+/)$", said[0].strip()
        )
        again = re.match(r"tartarus: from another terminal: (tartarus watch .*)$", said[1].strip())
        assert page and again, "".join(said) + sweep.stderr.read()
        command = shlex.split(again.group(1))
        assert "--user" in command and "--password-file" in command
        deadline = time.monotonic() + 60
        while not _state(page.group(1)).get("runs"):
            assert time.monotonic() < deadline and sweep.poll() is None, "no run on the page"
            time.sleep(0.2)
        watch = cli(*command[1:], env=env)
        m = re.match(r"tartarus watch: (http://127\.0\.0\.1:\d+/) ", watch.stdout.readline())
        assert m, watch.stderr.read()
        while not _state(m.group(1)).get("runs"):
            assert time.monotonic() < deadline and sweep.poll() is None, "not seen from afar"
            time.sleep(0.2)
        # the observer's account may listen, never publish
        arg = dict(zip(command[2::2], command[3::2], strict=False))
        password = Path(arg["--password-file"]).read_text()
        conf = client_config(
            ZenohSettings(), arg["--connect"], user=arg["--user"], password=password
        )
        with open_session(conf, joining=arg["--connect"]) as session:
            snap = msgspec.json.encode(Snapshot(**_snap(run="forged-run", nodes=20, adj=[])))
            for _ in range(5):
                session.put("tartarus/forged-run/watch", snap)
                time.sleep(0.05)
        time.sleep(0.5)
        assert "forged-run" not in _state(page.group(1))["runs"]
        assert _state(page.group(1))["run"] in _state(m.group(1))["runs"]
    finally:
        if watch is not None:
            err = _end(watch, 20)
            assert watch.returncode == 0, err
        _, err = sweep.communicate(timeout=180)
    assert sweep.returncode == 0, err
    assert (tmp_path / "o" / "runs.jsonl").read_text().count("\n") == 4


def test_the_replay_page_renders_in_the_browser(tmp_path):
    if CHROMIUM is None:
        pytest.skip("Chromium is not installed (.ci/run installs it)")
    from tartarus_py.cli import main

    out = tmp_path / "o"
    assert main(["emulate", "--out", str(out), "--nodes", "12", "--runs", "1", "--ipkts", "2",
                 "--quiet", "--jobs", "1", "--trace"]) == 0  # fmt: skip
    page = tmp_path / "r.html"
    assert main(["replay", str(out), "--run", "1", "--out", str(page)]) == 0
    dom = _browser(Path(page).as_uri(), "--dump-dom")
    assert 'data-frame="0"' in dom
    assert len(re.findall(r'class="node"', dom)) == 12
    assert len(re.findall(r'class="ipkt"', dom)) == 2
    assert 'data-frame="0"' in dom
    # The key the GIF has: solved, not solved, broadcast, dead, link, each iPkt, migrating.
    keys = re.findall(r'<span class="key">.*?</svg>([^<]+)</span>', dom)
    assert keys[:5] == ["solved", "not solved", "broadcast since the last frame", "dead", "link"]
    assert keys[5:7] == ["iPkt 0", "iPkt 1"] and "migrating" in keys[7], keys
