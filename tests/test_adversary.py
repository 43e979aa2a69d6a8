"""The adversary suite: a hostile client of the router tries every attack of docs/zenoh.md
("Frames and identities") on real runs of real processes over loopback.

The router is `tartarus router` without rules, so the hostile client can read and put
everything: it records the run's own frames and replays them, forges tokens, answers the
run's queries, sends odd ids, floods and oversize frames. It has no swarm key. Each attack
either leaves a run that completes with correct counts (every refusal counted under its
reason) or one that stops and is marked incomplete. The suite prints how many attacks it tried
and that none succeeded.
"""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import time

import pytest
import zenoh
from conftest import cli, marked_processes
from test_zenoh import _ppid, _rows, _wait_alive, node_pids, router

from tartarus_py.backends.zenoh.session import client_config, open_session
from tartarus_py.config import ZenohSettings

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

SWARM = {"TARTARUS_SWARM_KEY": "5a" * 32}
RUN = ["--runs", "1", "--until", "cap", "--quiet"]


class Hostile:
    """A session that records what the run says and tries attacks; `tried` counts them."""

    def __init__(self, session):
        self.s = session
        self.tried: list[str] = []
        self.frames: queue.SimpleQueue = queue.SimpleQueue()
        self.sub = session.declare_subscriber(
            "tartarus/**", lambda x: self.frames.put((str(x.key_expr), x.payload.to_bytes()))
        )

    def attack(self, name: str, key: str, payload: bytes, times: int = 1) -> None:
        self.tried.append(name)
        for _ in range(times):  # BLOCK: zenoh's default (DROP) would thin a flood
            self.s.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)

    def recorded(self, seconds: float) -> list[tuple[str, bytes]]:
        out, end = [], time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                out.append(self.frames.get(timeout=0.05))
            except queue.Empty:
                pass
        return out

    def close(self):
        self.sub.undeclare()


def _started(env, loc, tmp_path, nodes, *args):
    """A b-cast emulation of `nodes` node processes at `loc`, once every node is alive."""
    proc = cli(
        "emulate", "--backend", "zenoh", "--connect", loc, "--nodes", str(nodes),
        "--schemes", "bcast", *args, *RUN, "--out", str(tmp_path / "o"), env=env,
    )  # fmt: skip
    with open_session(client_config(ZenohSettings(), loc), joining=loc) as s:
        _wait_alive(s, nodes)
    return proc


def _report(name, tried):
    kinds = len(set(tried))
    print(f"adversary suite, {name}: {kinds} kinds of attack, {len(tried)} tries, none succeeded")


@pytest.mark.serial  # floods at a 0.05 s period: a second test beside it made nodes lag
def test_replays_forgeries_odd_ids_floods_and_forged_replies_change_nothing(tmp_path, marker):
    _, env = marker
    env = {**env, **SWARM}
    with router(env) as loc, open_session(client_config(ZenohSettings(), loc), joining=loc) as s:
        evil = Hostile(s)
        # Forged answers to every run's spec and topology queries, declared before the run:
        # the nodes must take the controller's answer and count these.
        forged = [
            s.declare_queryable(
                f"tartarus/*/{what}", lambda q: q.reply(str(q.key_expr), b"\x00" * 40)
            )
            for what in ("spec", "topo/*")
        ]
        evil.tried += ["forged spec reply", "forged topology reply"]
        proc = cli(
            "emulate", "--backend", "zenoh", "--connect", loc, "--nodes", "6",
            "--schemes", "ipkt", "--ipkts", "2", "--iterations", "120", "--period", "0.1",
            *RUN, "--out", str(tmp_path / "o"), env=env,
        )  # fmt: skip
        run = _wait_alive(s, 6)
        frames = evil.recorded(1.5)  # the run's own frames, as they went by
        data = [(k, f) for k, f in frames if "/rx/" in k]
        status = [(k, f) for k, f in frames if "/status/" in k]
        control = [(k, f) for k, f in frames if k.endswith("/ctl")]
        assert data and status and control, "the run said nothing to record"
        root = f"tartarus/{run}"
        for key, frame in data[:50]:
            evil.attack("replayed data frame", key, frame)
        key, frame = data[0]
        dst, src = key.split("/")[3], key.split("/")[-1]
        other = (int(src) + 1) % 6
        evil.attack("data frame under another sender's key", f"{root}/node/{dst}/rx/{other}", frame)
        evil.attack("data frame into another inbox", f"{root}/node/{other}/rx/{src}", frame)
        for key, frame in status[:20]:
            evil.attack("replayed status", key, frame)
        key, frame = status[0]
        node = int(key.rsplit("/", 1)[1])
        evil.attack("status under another node's key", f"{root}/status/{(node + 1) % 6}", frame)
        evil.attack("status as a report", f"{root}/report/{node}", frame)
        evil.attack("status as control", f"{root}/ctl", frame)
        for key, frame in control[:5]:
            evil.attack("replayed control (a beat, go)", key, frame)
        evil.attack("data frame as topology", f"{root}/topo/{node}", data[0][1])
        for odd in ("³", "99999999999", "-1", "abc", "6"):
            evil.attack(f"odd id {odd!r} in a status key", f"{root}/status/{odd}", status[0][1])
            evil.attack(f"odd id {odd!r} in an inbox key", f"{root}/node/0/rx/{odd}", data[0][1])
            evil.tried.append(f"forged token alive/{odd}")
            s.liveliness().declare_token(f"{root}/alive/{odd}").undeclare()
        evil.attack("oversize frame", f"{root}/node/0/rx/1", b"\x00" * (2 << 20))
        evil.attack("oversize control frame", f"{root}/ctl", b"\x00" * (2 << 20))
        evil.attack("flood of garbage", f"{root}/node/1/rx/0", b"\x01" * 64, times=5000)
        evil.attack("flood of control garbage", f"{root}/ctl", b"\x01" * 64, times=2000)
        _, err = proc.communicate(timeout=180)
        for q in forged:
            q.undeclare()
        evil.close()
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "o")
    # The run is whole: every node ran to its cap, every report came, nothing was lost.
    assert row["complete"], row["incomplete"]
    assert row["evaluations"] == 6 * 120 and row["dead_nodes"] == [] == row["hung_nodes"]
    r = row["rejected"]
    # ... and every attack is counted where it was refused.
    assert r.get("replay", 0) >= 1  # replayed data frames that reached a live epoch
    assert r.get("source", 0) >= 1 + 5  # another sender's key, odd inbox ids
    assert r.get("control-replay", 0) >= 20 + 5  # statuses at the controller, control at nodes
    assert r.get("control-source", 0) >= 1  # a status under another node's key
    assert r.get("control-mac", 0) >= 2 + 1  # status as report / as control, data as topology
    assert r.get("status-key", 0) >= 4  # '³', a too long id, '-1', 'abc' ('6': not in the run)
    assert r.get("size", 0) >= 1 and r.get("control-size", 0) >= 1
    assert r.get("mac", 0) >= 5000 and r.get("control-short", 0) + r.get("control-mac", 0) >= 2000
    _report("frames, tokens, replies, ids, floods", evil.tried)


@pytest.mark.serial  # liveness under load: issue 21, point 9
def test_a_sigstopped_node_is_evicted_as_hung_and_the_run_completes(tmp_path, marker):
    mark, env = marker
    env = {**env, **SWARM}
    with router(env) as loc:
        proc = _started(env, loc, tmp_path, 8, "--iterations", "150", "--period", "0.05")
        time.sleep(1.0)
        nodes = node_pids(mark, proc.pid)
        assert len(nodes) == 8
        stopped = nodes[2]
        os.kill(stopped, signal.SIGSTOP)
        try:
            _, err = proc.communicate(timeout=120)
        finally:
            with contextlib.suppress(ProcessLookupError):  # the launcher has killed it
                os.kill(stopped, signal.SIGCONT)
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "o")
    assert len(row["hung_nodes"]) == 1 and row["hung_nodes"] == row["dead_nodes"]
    assert row["complete"] is False and "(1 hung)" in " ".join(row["incomplete"])
    # The seven others ran to their cap: the hung one did not hold them up.
    assert row["evaluations"] >= 7 * 150
    # 150 iterations at 0.05 s is 7.5 s of run: the stall cost them well under its 3 s bound.
    assert row["wall_s"] < 7.5 + 3.0 + 8.0
    _report("a hung node", ["SIGSTOP a node"])


def test_a_killed_controller_leaves_no_node_behind(tmp_path, marker):
    mark, env = marker
    env = {**env, **SWARM}
    with router(env) as loc:
        proc = _started(env, loc, tmp_path, 4, "--iterations", "100000")
        time.sleep(0.5)
        proc.kill()  # SIGKILL: no clean-up of any kind
        proc.communicate(timeout=10)
        # Its node processes hear no beat, and end on their own within their grace.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            left = [p for p in marked_processes(mark) if _ppid(p) != os.getpid()]
            if not left:
                break
            time.sleep(0.2)
        assert not left, f"node processes {left} outlived their controller"
    # Nothing was written for a run that never finished (and the folder is a results folder).
    out = tmp_path / "o"
    assert not (out / "runs.jsonl").exists() or not (out / "runs.jsonl").read_text().strip()
    _report("a killed controller", ["SIGKILL the controller"])


def test_a_killed_router_cuts_the_run_short_and_its_row_says_so(tmp_path, marker):
    mark, env = marker
    env = {**env, **SWARM}
    server = cli("router", "--listen", "tcp/127.0.0.1:0", env=env)
    try:
        loc = server.stdout.readline().split()[-1]
        proc = _started(env, loc, tmp_path, 4, "--iterations", "100000", "--router-grace", "3")
        time.sleep(0.5)
        server.kill()  # SIGKILL: gone for good
        server.communicate(timeout=10)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=90)
        took = time.monotonic() - t0
    finally:
        if server.poll() is None:
            server.kill()
            server.communicate()
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "o")
    assert row["complete"] is False and "router lost" in row["incomplete"]
    assert row["reports_missing"] == [0, 1, 2, 3]
    assert "did not complete as planned" in err
    assert took < 3 + 5 + 10  # the grace, the nodes' end, and slack: not the run's 10,000 s
    _report("a killed router", ["SIGKILL the router"])
