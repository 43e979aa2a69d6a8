"""The zenoh backend with real processes and real sessions on loopback.

Every router listens on port 0 (its real port is read back), multicast scouting is off, and
every run has its own run id in its keys. Launchers and routers run as subprocesses through
the real command line, so the test process never forks after opening a session and no
forkserver outlives a test; every process a test starts is found by an environment marker
and must be gone when the test ends.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from statistics import fmean

import pytest
from conftest import certificates, cli, marked_processes

from tartarus_py.backends.zenoh.accounts import node_password
from tartarus_py.backends.zenoh.control import ControlEnvelope, Stop
from tartarus_py.backends.zenoh.session import ZenohError, client_config, open_session
from tartarus_py.config import RunParams, ZenohSettings
from tartarus_py.core.codec import Codec
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.ipm.messages import Hello

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

USERS = "controller:cpw\nnode:npw\n"
# A short broadcast run, for tests that only need a whole run to work end to end.
TINY_BCAST = [
    "--nodes",
    "4",
    "--runs",
    "1",
    "--schemes",
    "bcast",
    "--until",
    "cap",
    "--iterations",
    "20",
]
SECURE_ACCOUNTS = [
    "--user",
    "controller",
    "--password",
    "cpw",
    "--node-user",
    "node",
    "--node-password",
    "npw",
]


@contextmanager
def router(env, *extra):
    """`tartarus router` on a free loopback port; yields its locator."""
    proc = cli("router", "--listen", extra[0] if extra else "tcp/127.0.0.1:0", *extra[1:], env=env)
    try:
        line = proc.stdout.readline()
        assert line.startswith("tartarus router: listening on "), proc.stderr.read()
        # "listening on LOCATOR[ LOCATOR...][, joining ENDPOINT]": its own first locator
        # (the last word of a chained router's line is the router it joins).
        yield line.removeprefix("tartarus router: listening on ").split(",")[0].split()[0]
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def _rows(out):
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


def _emulate(env, out, *args, timeout=240):
    proc = cli("emulate", "--backend", "zenoh", "--quiet", "--out", str(out), *args, env=env)
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def _wait_alive(session, count, timeout=30.0):
    """Wait until `count` node liveliness tokens of one run are up; return that run's id."""
    seen: queue.SimpleQueue = queue.SimpleQueue()
    sub = session.liveliness().declare_subscriber(
        "tartarus/*/alive/*", lambda s: seen.put(str(s.key_expr)), history=True
    )
    try:
        keys: set[str] = set()
        deadline = time.monotonic() + timeout
        while len(keys) < count:
            keys.add(seen.get(timeout=max(0.01, deadline - time.monotonic())))
        return next(iter(keys)).split("/")[1]
    finally:
        sub.undeclare()


# --- agreement with the sim backend -------------------------------------------------------


def gamma_agrees_with_sim(zen: list[dict], scheme: str, ipkts: int) -> list[dict]:
    """Check that zenoh rows `zen` (20 nodes, cap 40, a 30 ms hello window) have the γ of 10
    sim runs of the same cell, and that their hello replies came in time; the sim rows."""
    p = RunParams(until="cap", iterations=40, hello_timeout=0.3)
    sim = [run_one(RunSpec.make(20, scheme, ipkts, run=r, params=p)) for r in range(10)]
    # On zenoh a late reply says the machine could not answer in time, which the γ check
    # would then blame.
    replies = sum(r["by_kind"].get("hello-reply", {}).get("receives", 0) for r in zen)
    late = sum(r["late_replies"] for r in zen)
    assert late <= 0.05 * max(1, replies), f"{late} of {replies} replies late: too loaded"
    g_zen, g_sim = fmean(r["gamma"] for r in zen), fmean(r["gamma"] for r in sim)
    # 10 % as the issue asks for b-cast (the mean of 3 runs varies by 3 % in sim). For
    # iPkts the mean of 3 runs itself varies by 6.4 % (iPkt placement and topology), so a
    # 10 % band would fail by chance about one time in six; 15 % keeps it about 1 in 50.
    tolerance = 0.10 if scheme == "bcast" else 0.15
    assert abs(g_zen - g_sim) <= tolerance * g_sim, (scheme, g_zen, g_sim)
    return sim


def test_zenoh_agrees_with_sim_on_gamma(tmp_path, marker):
    _, env = marker
    # Hello replies get 0.3 iteration (30 ms) on both backends, not the default 0.1: on a
    # machine running other tests beside it, replies missed the default 10 ms window, fewer
    # iPkts moved and iPkt γ fell 19 % below the sim's (docs/zenoh.md, "A machine too
    # small", measures that). With 30 ms and three CPU hogs beside it no reply was late.
    window = ["--hello-timeout", "0.3"]
    cap = ["--nodes", "20", "--runs", "3", "--ipkts", "2", "--until", "cap", "--iterations", "40"]
    rc, err = _emulate(env, tmp_path / "cap", *cap, *window)
    assert rc == 0, err
    for scheme, x in (("bcast", 0), ("ipkt", 2)):
        zen = [r for r in _rows(tmp_path / "cap") if r["scheme"] == scheme]
        assert len(zen) == 3 and all(r["backend"] == "zenoh" and r["period"] == 0.1 for r in zen)
        assert all(r["dead_nodes"] == [] and r["reports_missing"] == [] for r in zen)
        assert all(r["sends"] == r["receives"] for r in zen)  # unicast, nothing lost
        sim = gamma_agrees_with_sim(zen, scheme, x)
        # In the sim every reply makes its window (latency 0.01 iteration).
        assert all(r["late_replies"] == 0 for r in sim)
        # One row builder: the same keys, with the same meanings (docs/results.md); e.g.
        # end_time is when the run was quiesced, here once every node reached the cap.
        assert set(zen[0]) == set(sim[0])
        # CPU while the run ran, start-up left out; zenoh's own threads' share in every row.
        assert all(r["cpu_us_per_iteration"] > 0 for r in zen + sim)
        assert all(0 < r["cpu_parts_us"]["zenoh-threads"] < r["cpu_us_per_iteration"] for r in zen)
        e_zen, e_sim = fmean(r["end_time"] for r in zen), fmean(r["end_time"] for r in sim)
        assert abs(e_zen - e_sim) <= 0.1 * e_sim, (e_zen, e_sim)


def test_zenoh_agrees_with_sim_on_eta(tmp_path, marker):
    _, env = marker
    conv = ["--nodes", "20", "--runs", "5", "--ipkts", "2"]
    rc, err = _emulate(env, tmp_path / "conv", *conv)
    assert rc == 0, err
    for scheme, x in (("bcast", 0), ("ipkt", 2)):
        zen = [r for r in _rows(tmp_path / "conv") if r["scheme"] == scheme]
        assert len(zen) == 5 and not any(r["censored"] for r in zen)
        sim = [run_one(RunSpec.make(20, scheme, x, run=r)) for r in range(10)]
        # The mean of the zenoh runs' η lies within the range of 10 sim runs (a single run would
        # fall outside the range of 10 others 2 times in 11 by chance alone).
        etas = [r["eta"] for r in sim]
        eta_zen = [r["eta"] for r in zen]
        assert min(etas) <= fmean(eta_zen) <= max(etas), (scheme, eta_zen, etas)


# --- bad packets, dead nodes ----------------------------------------------------------------


def test_forged_and_corrupt_packets_are_counted_and_the_nodes_run_on(tmp_path, marker):
    _, env = marker
    with router(env) as loc:
        proc = cli(
            "emulate",
            "--backend",
            "zenoh",
            "--connect",
            loc,
            "--nodes",
            "5",
            "--schemes",
            "ipkt",
            "--ipkts",
            "1",
            "--runs",
            "1",
            "--until",
            "cap",
            "--iterations",
            "80",
            "--quiet",
            "--out",
            str(tmp_path / "o"),
            env=env,
        )
        with open_session(client_config(ZenohSettings(), loc), joining=loc) as s:
            run = _wait_alive(s, 5)
            time.sleep(0.5)  # the run is iterating
            stranger = OrGateSharing.wire.codec(b"s" * 32)
            good_shape = stranger.encode(1, Hello(seq=1))
            rx = f"tartarus/{run}/node/0/rx/1"
            s.put(rx, good_shape)  # signed with another key
            s.put(rx, good_shape[:20])  # truncated
            s.put(rx, b"\x00" * 64)  # garbage
            s.put(f"tartarus/{run}/node/3/rx/1", good_shape)  # into another node's inbox
            forged_stop = Codec(b"s" * 32, ControlEnvelope, channel=b"ctl").seal(
                ControlEnvelope(2**31, 1, Stop())
            )
            s.put(f"tartarus/{run}/ctl", forged_stop)  # must not stop anyone
            _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "o")
    assert row["rejected"].get("mac") == 3 and row["rejected"].get("short") == 1
    assert row["rejected"].get("control-mac", 0) == 5  # every node saw the forged stop ...
    assert row["evaluations"] == 5 * 80  # ... and ran on to the cap
    assert row["reports_missing"] == [] and row["dead_nodes"] == []


def _ppid(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


def node_pids(mark: str, launcher: int) -> list[int]:
    """The node processes of a launcher started by this test: the children of its forkserver
    (the launcher's and this process's own children are not nodes)."""
    return [
        p
        for p in marked_processes(mark)
        if p != launcher and _ppid(p) not in (launcher, os.getpid())
    ]


def test_a_node_killed_mid_run_is_reported_and_the_run_completes(tmp_path, marker):
    mark, env = marker
    with router(env) as loc:
        proc = cli(
            "emulate",
            "--backend",
            "zenoh",
            "--connect",
            loc,
            "--nodes",
            "10",
            "--schemes",
            "ipkt",
            "--ipkts",
            "2",
            "--runs",
            "1",
            "--until",
            "cap",
            "--iterations",
            "60",
            "--quiet",
            "--out",
            str(tmp_path / "o"),
            env=env,
        )
        with open_session(client_config(ZenohSettings(), loc), joining=loc) as s:
            _wait_alive(s, 10)
        time.sleep(0.5)
        nodes = node_pids(mark, proc.pid)
        assert len(nodes) == 10
        os.kill(nodes[3], signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "o")
    assert len(row["dead_nodes"]) == 1
    assert row["reports_missing"] == row["dead_nodes"]
    assert row["evaluations"] >= 9 * 60
    # the row is kept, marked as a run that did not go as planned, and left out of summaries
    assert row["complete"] is False and "1 dead nodes" in row["incomplete"]
    assert "did not complete as planned" in err


# --- security -------------------------------------------------------------------------------


def test_wrong_password_cannot_join_and_says_so(tmp_path, marker):
    _, env = marker
    users = tmp_path / "users"
    users.write_text(USERS)
    users.chmod(0o600)
    with router(env, "tcp/127.0.0.1:0", "--users-file", str(users)) as loc:
        rc, err = _emulate(
            env,
            tmp_path / "o",
            "--connect",
            loc,
            "--user",
            "controller",
            "--password",
            "wrong",
            "--nodes",
            "3",
            "--runs",
            "1",
        )
        assert rc == 2 and err.count("\n") == 1, err
        assert "refused this session (wrong user or password" in err
        key = {**env, "TARTARUS_SWARM_KEY": "ab" * 16}
        node = cli(
            "node",
            "--connect",
            loc,
            "--run",
            "x",
            "--id",
            "0",
            "--user",
            "node",
            "--password",
            "nope",
            env=key,
        )
        _, err = node.communicate(timeout=30)
        assert node.returncode == 2 and "refused this session" in err and err.count("\n") == 1
        # The right passwords work: a whole run through the secured router.
        rc, err = _emulate(
            env,
            tmp_path / "ok",
            "--connect",
            loc,
            *SECURE_ACCOUNTS,
            *TINY_BCAST,
        )
        assert rc == 0, err
        assert "cpw" not in (tmp_path / "ok" / "config.toml").read_text()  # no secrets written


def secure_files(tmp_path):
    """A users file (the controller and an observer, `watcher`) and a node master password
    file, both private: what a router with node accounts and an ACL is given."""
    users = tmp_path / "users"
    users.write_text("controller:cpw\nwatcher:wpw\n")
    users.chmod(0o600)
    master = tmp_path / "master"
    master.write_text("node-master-password\n")
    master.chmod(0o600)
    return users, master


def test_the_acl_denies_by_default_and_binds_each_node_to_its_own_keys(tmp_path, marker):
    _, env = marker
    users, master = secure_files(tmp_path)
    with router(
        env,
        "tcp/127.0.0.1:0",
        "--users-file",
        str(users),
        "--acl",
        "on",
        "--user",
        "controller",
        "--node-accounts",
        "4",
        "--node-password-file",
        str(master),
    ) as loc:
        z = ZenohSettings()
        got: queue.SimpleQueue = queue.SimpleQueue()

        def session(user, password):
            return open_session(client_config(z, loc, user=user, password=password), joining=loc)

        one = node_password("node-master-password", "node-1")
        # Three sessions: a put is seen by its own session's subscribers without the router.
        with (
            session("controller", "cpw") as ctl,
            session("node-1", one) as node,
            session("watcher", "wpw") as watcher,
            session("controller", "cpw") as observer,
        ):
            sub = observer.declare_subscriber("tartarus/r1/**", lambda s: got.put(str(s.key_expr)))
            time.sleep(0.3)
            allowed = [
                "tartarus/r1/status/1",
                "tartarus/r1/node/0/rx/1",
                "tartarus/r1/node/0/now/1",  # a hello: the frame that wakes node 0
                "tartarus/r1/report/1",
            ]
            denied = [
                "tartarus/r1/node/0/now/2",  # ... as if from node 2
                "tartarus/r1/ctl",  # control and topology: the controller's
                "tartarus/r1/topo/1",
                "tartarus/r1/topo/0",
                "tartarus/r1/status/2",  # another node's keys
                "tartarus/r1/report/0",
                "tartarus/r1/node/0/rx/2",  # a frame in node 0's inbox as if from node 2
                "tartarus/r1/other",  # anything not named
            ]
            for key in allowed + denied:
                node.put(key, b"x")
            watcher.put("tartarus/r1/status/3", b"x")  # an account that is no node: nothing
            ctl.put("tartarus/r1/ctl", b"y")  # the controller may
            # A node hears its own share of the topology, and no other node's (topology.py).
            heard: queue.SimpleQueue = queue.SimpleQueue()
            shares = [
                node.declare_subscriber(key, lambda x: heard.put(str(x.key_expr)))
                for key in ("tartarus/r1/topo/0", "tartarus/r1/topo/1", "tartarus/r1/topo/*",
                            "tartarus/r1/**")
            ]  # fmt: skip
            answers = ctl.declare_queryable(
                "tartarus/r1/topo/*", lambda q: q.reply(str(q.key_expr), b"share")
            )
            time.sleep(0.3)
            for i in (0, 1):
                ctl.put(f"tartarus/r1/topo/{i}", b"t")
            time.sleep(0.5)
            # (its own share reaches each of its subscriptions that match it; no other's does)
            assert {heard.get() for _ in range(heard.qsize())} == {"tartarus/r1/topo/1"}
            asked = {
                i: [r for r in node.get(f"tartarus/r1/topo/{i}", timeout=0.5) if r.ok]
                for i in (0, 1)
            }
            assert len(asked[1]) == 1 and asked[0] == []  # its own share only
            for d in (*shares, answers):
                d.undeclare()
            # A node cannot answer the run's queries, nor declare another node's token.
            forged = node.declare_queryable(
                "tartarus/r1/spec", lambda q: q.reply("tartarus/r1/spec", b"forged")
            )
            token = node.liveliness().declare_token("tartarus/r1/alive/2")
            own = node.liveliness().declare_token("tartarus/r1/alive/1")
            time.sleep(0.5)
            assert not [r for r in observer.get("tartarus/r1/spec", timeout=0.5) if r.ok]
            alive = [
                str(r.ok.key_expr)
                for r in observer.liveliness().get("tartarus/r1/alive/*", timeout=1.0)
            ]
            assert alive == ["tartarus/r1/alive/1"]
            for d in (forged, token, own):
                d.undeclare()
            # the admin space is the controller's
            assert not [r for r in node.get(f"@/{observer.zid()}/**", timeout=0.5) if r.ok]
            sub.undeclare()
        keys = []
        while not got.empty():
            keys.append(got.get())
        assert sorted(keys) == sorted(
            [*allowed, "tartarus/r1/ctl", "tartarus/r1/topo/0", "tartarus/r1/topo/1"]
        )
        # A whole run through it, every node process logged in as its own account.
        rc, err = _emulate(
            env,
            tmp_path / "o",
            "--connect",
            loc,
            "--user",
            "controller",
            "--password",
            "cpw",
            "--node-password-file",
            str(master),
            "--acl",
            "on",
            "--nodes",
            "4",
            "--runs",
            "1",
            "--schemes",
            "ipkt",
            "--ipkts",
            "1",
            "--until",
            "cap",
            "--iterations",
            "20",
        )
        assert rc == 0, err
        (row,) = _rows(tmp_path / "o")
        assert row["evaluations"] == 4 * 20 and row["reports_missing"] == []
        assert row["complete"], row["incomplete"]


def test_tls_router_and_a_run_over_it(tmp_path, marker):
    _, env = marker
    c = certificates(tmp_path)
    with router(
        env, "tls/127.0.0.1:0", "--tls-cert", c["cert.pem"], "--tls-key", c["key.pem"]
    ) as loc:
        assert loc.startswith("tls/")
        with pytest.raises(ZenohError, match="refused this session"):
            open_session(client_config(ZenohSettings(), loc), joining=loc)  # CA not trusted
        rc, err = _emulate(
            env,
            tmp_path / "o",
            "--connect",
            loc,
            "--tls-root-ca",
            c["ca.pem"],
            *TINY_BCAST,
        )
        assert rc == 0, err
        (row,) = _rows(tmp_path / "o")
        assert row["evaluations"] == 4 * 20 and row["sends"] == row["receives"] > 0


def test_mutual_tls_refuses_a_client_without_a_certificate_and_runs_with_one(tmp_path, marker):
    _, env = marker
    c = certificates(tmp_path)
    tls = ["--tls-cert", c["cert.pem"], "--tls-key", c["key.pem"], "--tls-root-ca", c["ca.pem"]]
    with router(env, "tls/127.0.0.1:0", *tls) as loc:
        trusting = ZenohSettings(tls_root_ca=c["ca.pem"], connect=loc)
        with pytest.raises(ZenohError, match="refused this session"):
            open_session(client_config(trusting, loc), joining=loc)  # no certificate of its own
        rc, err = _emulate(env, tmp_path / "o", "--connect", loc, *tls, *TINY_BCAST)
        assert rc == 0, err
        (row,) = _rows(tmp_path / "o")
        assert row["evaluations"] == 4 * 20 and row["complete"]


# --- errors a user can cause ----------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_user_errors_are_one_line_and_exit_2(tmp_path, marker):
    _, env = marker
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        proc = cli("router", "--listen", f"tcp/127.0.0.1:{port}", env=env)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 2 and err.count("\n") == 1 and "already in use" in err
        rc, err = _emulate(
            env, tmp_path / "o", "--listen", f"tcp/127.0.0.1:{port}", "--nodes", "3", "--runs", "1"
        )
        assert rc == 2 and err.count("\n") == 1 and "already in use" in err
    rc, err = _emulate(
        env,
        tmp_path / "o",
        "--connect",
        f"tcp/127.0.0.1:{_free_port()}",
        "--nodes",
        "3",
        "--runs",
        "1",
    )
    assert rc == 2 and err.count("\n") == 1 and "cannot reach a zenoh router" in err
    bad = tmp_path / "bad.pem"
    bad.write_text("not a certificate")
    rc, err = _emulate(
        env,
        tmp_path / "o",
        "--listen",
        "tls/127.0.0.1:0",
        "--tls-cert",
        str(bad),
        "--tls-key",
        str(bad),
        "--nodes",
        "3",
        "--runs",
        "1",
    )
    assert rc == 2 and err.count("\n") == 1 and "is not a PEM file" in err
    rc, err = _emulate(
        env,
        tmp_path / "o",
        "--tls-root-ca",
        str(tmp_path / "missing.pem"),
        "--connect",
        "tls/127.0.0.1:1",
        "--nodes",
        "3",
        "--runs",
        "1",
    )
    assert rc == 2 and err.count("\n") == 1 and "does not exist" in err


def test_a_spec_naming_an_unknown_experiment_is_one_line_and_exit_2(tmp_path, marker):
    """A validly signed spec for an experiment this installation does not have: the node
    refuses it in one line, whatever else the controller says."""
    import msgspec

    from tartarus_py.backends.zenoh.control import CONTROLLER, Channels, Epoch, Spec, spec_codec
    from tartarus_py.backends.zenoh.topology import shares_of
    from tartarus_py.core.codec import run_key

    _, env = marker
    key = b"\x11" * 32
    nonce = b"n" * 16
    plane = Channels(run_key(key, "r1", nonce), CONTROLLER)
    spec = Spec(
        experiment="weather", spec=msgspec.Raw(msgspec.msgpack.encode({})), nodes=2, nonce=nonce
    )
    with router(env) as loc:
        # The test's session answers as a controller would; the node is a separate process,
        # started (fork + exec) after the session is open, which runs no Python in the child.
        with open_session(client_config(ZenohSettings(), loc), joining=loc) as s:
            answers = {
                "spec": spec_codec(key, "r1").seal(ControlEnvelope(CONTROLLER, 1, spec)),
                "topo/0": plane.seal("topo", shares_of(0, [Epoch(epoch=0, adj=[[1], [0]])])),
            }
            qs = [
                s.declare_queryable(
                    f"tartarus/r1/{name}", lambda q, b=body, n=name: q.reply(f"tartarus/r1/{n}", b)
                )
                for name, body in answers.items()
            ]
            node = cli(
                "node", "--connect", loc, "--run", "r1", "--id", "0",
                env={**env, "TARTARUS_SWARM_KEY": key.hex()},
            )  # fmt: skip
            _, err = node.communicate(timeout=60)
            for q in qs:
                q.undeclare()
    assert node.returncode == 2 and err.count("\n") == 1, err
    assert "unknown experiment 'weather'" in err


def _example_program() -> str:
    """The oldest-first program of the example plugin package (examples/), as its source."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "tartarus-example-plugins"
    spec = importlib.util.spec_from_file_location(
        "oldest_first", path / "tartarus_example" / "oldest_first.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.source


OLDEST_FIRST = _example_program()


def test_a_policy_registered_in_python_runs_in_node_processes(marker):
    """The spec carries a user policy's source, signed: node processes trust and run it."""
    _, env = marker
    script = (
        "import tartarus_py\n"
        "from tartarus_py.ipm.registry import register_policy\n"
        f"register_policy('oldest-first', {OLDEST_FIRST!r})\n"
        "row = tartarus_py.emulate(nodes=6, scheme='ipkt', ipkts=2, policy='oldest-first',\n"
        "    backend='zenoh', until='cap', iterations=40)\n"
        "print(row['policy'], row['migrations'], sorted(row['rejected']), row['dead_nodes'])\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=180
    )
    assert proc.returncode == 0, proc.stderr
    policy, migrations, rest = proc.stdout.split(maxsplit=2)
    assert policy == "oldest-first" and int(migrations) > 0 and rest.strip() == "[] []"


def test_sigterm_ends_a_zenoh_sweep_like_ctrl_c_with_its_resume_line(tmp_path, marker):
    """A service manager's `kill PID`: the launcher ends its nodes and its private router's
    folder goes, then the same resume line as Ctrl-C, exit status 143 (it printed none and
    left the folder)."""
    mark, env = marker
    env = {**env, "TMPDIR": str(tmp_path)}  # the private router's folder is made here
    out = tmp_path / "o"
    proc = cli(
        "emulate", "--backend", "zenoh", "--nodes", "4", "--schemes", "bcast", "--runs", "30",
        "--until", "cap", "--iterations", "30", "--quiet", "--out", str(out), env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if (out / "runs.jsonl").exists() and (out / "runs.jsonl").read_bytes().count(b"\n"):
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "terminated; finished runs are in" in err, err
    assert "to resume" in err and err.strip().count("\n") == 0, err
    assert not list(tmp_path.glob("tartarus-*")), "the private router's folder was left"
    deadline = time.monotonic() + 10
    while marked_processes(mark) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert marked_processes(mark) == []
