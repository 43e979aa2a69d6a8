"""Swarms across hosts (tartarus_py/backends/zenoh/hosts.py, hostagent.py): host agents take
the nodes a controller places on them, over chained routers; on loopback, and across network
namespaces joined by veth links, each "host" with its own address and its own router."""

from __future__ import annotations

import signal
import time
from collections import Counter
from contextlib import ExitStack

import pytest
from conftest import cli
from netns import Lines, hosted, in_ns, ip, netns_reason, router_pids
from test_zenoh import _rows, router

from tartarus_py.backends.zenoh.control import PROTOCOL
from tartarus_py.backends.zenoh.hosts import (
    HOST_GRACE_S,
    HostFrame,
    HostPool,
    Offer,
    Refuse,
    Release,
    Signer,
    Taken,
    offer_key,
)
from tartarus_py.backends.zenoh.liveness import GONE_GRACE_S
from tartarus_py.config import RunParams
from tartarus_py.experiments.orgate.experiment import RunSpec
from tartarus_py.experiments.orgate.runs import run_one

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

KEY = "5a" * 32


def _offer(signer: Signer, **fields) -> tuple[str, bytes]:
    """An offer of `signer`'s host, on its host's key."""
    name = fields.setdefault("name", signer.codec.channel.decode().split("/")[1])
    fields.setdefault("protocol", PROTOCOL)
    return offer_key(name), signer.seal(Offer(**fields))


def test_a_host_of_another_protocol_is_refused_in_one_line_and_not_taken():
    key = bytes.fromhex(KEY)
    pool = HostPool(key, 2)
    for theirs in (0, PROTOCOL + 1):
        ((_, answer),) = pool.on_offer(*_offer(Signer(key, "agent-a", "a"), slots=4,
                                                protocol=theirs), 0.0)  # fmt: skip
        assert isinstance(answer, Refuse) and f"this run protocol {PROTOCOL}" in answer.why
    assert not pool.hosts
    assert pool.on_offer(*_offer(Signer(key, "agent-a", "a"), slots=4), 0.0)[0][1] == Taken(pool.me)


def test_the_pool_takes_the_first_names_places_by_slots_and_refuses_the_rest():
    key = bytes.fromhex(KEY)
    pool = HostPool(key, 2)
    a, b, c, a2 = (Signer(key, f"agent-{x}", n) for x, n in zip("abcd", "abca", strict=True))
    assert pool.on_offer(*_offer(a, slots=30), 0.0)[0][1] == Taken(pool.me)
    assert pool.on_offer(*_offer(b, slots=10), 0.0)[0][1] == Taken(pool.me)
    assert pool.complete()
    ((_, late),) = pool.on_offer(*_offer(c, slots=5), 0.0)
    ((_, twice),) = pool.on_offer(*_offer(a2, slots=5), 0.0)
    assert isinstance(late, Refuse) and "already has its 2 hosts" in late.why
    assert isinstance(twice, Refuse) and "already taken" in twice.why
    assert pool.place(40) == {"a": list(range(30)), "b": list(range(30, 40))}
    with pytest.raises(ValueError, match="do not fit"):
        pool.place(41)
    # Never more nodes on a host than its slots, however the shares round.
    odd = HostPool(key, 4)
    for name, slots in zip("wxyz", (3, 3, 3, 1), strict=True):
        odd.on_offer(*_offer(Signer(key, f"agent-{name}", name), slots=slots), 0.0)
    for nodes in range(11):
        placed = odd.place(nodes)
        assert sorted(i for ns in placed.values() for i in ns) == list(range(nodes))
        assert all(len(placed[n]) <= s for n, s in zip("wxyz", (3, 3, 3, 1), strict=True))
    # Offers are heartbeats, each answered (the agent hears its controller); a replayed one
    # is refused and keeps nobody alive.
    where, frame = _offer(a, slots=30, taken_by=pool.me)
    assert [m for _, m in pool.on_offer(where, frame, 2.0)] == [Taken(pool.me)]
    assert pool.on_offer(where, frame, 10.0) == []
    assert pool.rejected["host-replay"] == 1
    # Both late together (8 and 10 s) is load, not death; past GONE_GRACE_S both are gone.
    assert pool.gone(3.0) == pool.gone(10.0) == [] and pool.gone(22.5) == ["a", "b"]
    assert pool.on_offer(offer_key("a"), b"\x00" * 60, 0.0) == []
    assert pool.rejected["host-mac"] == 1
    assert [type(m) for _, m in pool.release()] == [Release, Release]


def test_a_host_is_gone_when_silent_longer_than_its_peers_not_when_all_are_late():
    key = bytes.fromhex(KEY)
    pool = HostPool(key, 4)
    signers = {n: Signer(key, f"agent-{n}", n) for n in "abcd"}
    for s in signers.values():
        pool.on_offer(*_offer(s, slots=10), 0.0)

    def offers(at: float, names: str) -> None:
        for n in names:
            pool.on_offer(*_offer(signers[n], slots=10, taken_by=pool.me), at)

    # Every host late together (a loaded machine): nobody is given up on before the outer
    # bound, which the whole swarm's silence reaches at last.
    assert pool.gone(15.0) == [] and pool.gone(GONE_GRACE_S + 0.5) == list("abcd")
    # d killed at 6.5 while the others keep offering: gone once silent past HOST_GRACE_S.
    offers(6.5, "abcd")
    offers(9.0, "abc")
    assert pool.gone(9.4) == []
    offers(9.5, "abc")
    assert pool.gone(6.5 + HOST_GRACE_S + 0.1) == ["d"]
    # A lone host has no peers to be judged against: only the outer bound.
    lone = HostPool(key, 1)
    lone.on_offer(*_offer(signers["a"], slots=10), 0.0)
    assert lone.gone(10.0) == [] and lone.gone(GONE_GRACE_S + 0.1) == ["a"]
    # Checked: with the fixed 3 s bound of before, the first assertion fails (every host
    # gone at 15 s).


def test_host_frames_are_bound_to_their_host_by_the_node_master():
    """With node accounts, a robot holding the swarm key (but not the node master) can neither
    offer under a host's name nor give a host orders; and no signer can offer for another
    host's key, or flood a controller with names or senders."""
    from collections import Counter

    from tartarus_py.backends.zenoh.hosts import NAMES, SENDERS, Assign

    key, master = bytes.fromhex(KEY), "node-master-password"
    pool = HostPool(key, 1, master)
    real = Signer(key, "agent-real", "lab1", master)
    robot = Signer(key, "agent-robot", "lab1")  # the swarm key only
    assert pool.on_offer(*_offer(robot, slots=100_000), 0.0) == []
    assert pool.rejected["host-mac"] == 1 and not pool.hosts
    other = Signer(key, "agent-other", "lab2", master)  # a host's key, for another's name
    assert pool.on_offer(offer_key("lab1"), other.seal(Offer(name="lab2", slots=9)), 0.0) == []
    assert pool.rejected["host-mac"] == 2  # lab2's key does not open lab1's channel
    assert pool.on_offer(offer_key("lab2"), other.seal(Offer(name="lab1", slots=9)), 0.0) == []
    assert pool.rejected["host-name"] == 1 and not pool.hosts
    assert pool.on_offer(*_offer(real, slots=4), 0.0)[0][1] == Taken(pool.me)
    assert pool.hosts == {"lab1": ("agent-real", 4)}
    # The agent opens only its controller's orders, signed with its host's key.
    rejected: Counter[str] = Counter()
    order = robot.codec.seal(HostFrame(pool.me, 10**6, Assign(run="bogus", nodes=[0])))
    assert real.open(order, rejected) is None and rejected["host-mac"] == 1
    k = pool.agent_key("lab1")
    opened = real.open(pool.seal(k, Assign(run="r1", nodes=[0, 1])), rejected)
    assert opened is not None and opened.msg == Assign(run="r1", nodes=[0, 1])
    # Made-up names and sender ids are bounded.
    for n in range(NAMES + 5):
        pool.on_offer(*_offer(Signer(key, "x", f"fake{n}"), slots=1), 0.0)
    assert pool.rejected["host-names"] >= 4 and len(pool.signers) <= 1 + NAMES
    for n in range(SENDERS + 3):
        real.open(Signer(key, f"s{n}", "lab1", master).seal(Release()), rejected)
    assert rejected["host-senders"] >= 3


def test_a_frame_numbered_far_ahead_cannot_deafen_a_host_to_its_controller():
    """A forged Assign numbered 2**61 set the agent's last number out of reach of the real
    controller's, which was refused ever after."""
    from collections import Counter

    from tartarus_py.backends.zenoh.hosts import Assign

    key = bytes.fromhex(KEY)
    agent, controller = Signer(key, "agent-a", "a"), Signer(key, "controller-1", "a")
    forged = agent.codec.seal(HostFrame("controller-1", 2**61, Assign(run="bogus", nodes=[0])))
    rejected: Counter[str] = Counter()
    assert agent.open(forged, rejected) is None and rejected["host-future"] == 1
    real = agent.open(controller.seal(Assign(run="r1", nodes=[0, 1])), rejected)
    assert real is not None and real.msg.run == "r1"


def test_hosts_run_a_sweep_through_chained_routers_and_extra_agents_are_refused(tmp_path, marker):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": KEY}
    with ExitStack() as stack:
        top = stack.enter_context(router(env))
        # A second machine's router, chained to the first: its host's nodes talk through it.
        low = stack.enter_context(router(env, "tcp/127.0.0.1:0", "--connect", top))
        h1 = Lines(cli("host", "--connect", low, "--slots", "3", "--name", "h1", env=env))
        h2 = Lines(cli("host", "--connect", top, "--slots", "3", "--name", "h2", env=env))
        stack.callback(h1.end)
        stack.callback(h2.end)
        out = tmp_path / "o"
        run = cli(
            "emulate", "--backend", "zenoh", "--connect", top, "--hosts", "2", "--nodes", "6",
            "--runs", "2", "--schemes", "bcast,ipkt", "--ipkts", "2", "--until", "cap",
            "--iterations", "40", "--quiet", "--out", str(out),
            "--nodes-per-process", "2", env=env,  # packed on the hosts: 0-1, 2 | 3-4, 5
        )  # fmt: skip
        h1.wait_for("taken by")
        h2.wait_for("taken by")
        twice = cli("host", "--connect", top, "--slots", "3", "--name", "h1", env=env)
        late = cli("host", "--connect", low, "--slots", "3", "--name", "h9", env=env)
        for proc, why in ((twice, "already taken"), (late, "already has its 2 hosts")):
            _, err = proc.communicate(timeout=60)
            assert proc.returncode == 2 and err.count("\n") == 1, err
            assert err.startswith("tartarus host: refused:") and why in err, err
        _, err = run.communicate(timeout=240)
        assert run.returncode == 0, err
    rows = _rows(out)
    assert len(rows) == 4
    for r in rows:
        assert r["complete"] and r["sends"] == r["receives"] > 0, r["incomplete"]
        assert sorted(r["hosts"]) == ["h1", "h2"]
        assert sorted(i for ns in r["hosts"].values() for i in ns) == list(range(6))
        assert r["processes"] == 4 and r["evaluations"] == 6 * 40


@pytest.mark.skipif(netns_reason() is not None, reason=str(netns_reason()))
@pytest.mark.serial  # liveness under load: issue 21, point 9
def test_sixty_nodes_over_four_namespaced_hosts_packed_agree_with_sim_and_survive_a_dead_host(
    tmp_path, marker
):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": KEY}
    nodes, iterations = 60, 40
    with hosted(4, 15, env) as (ctl, hosts, endpoint, agents):
        common = [
            "emulate", "--backend", "zenoh", "--connect", endpoint, "--hosts",
            "4", "--nodes", str(nodes), "--runs", "1", "--schemes", "bcast", "--until", "cap",
            "--iterations", str(iterations), "--quiet",
        ]  # fmt: skip
        t0 = time.monotonic()
        # Packed, 5 nodes a process (issue 23, point 4: the CI-sized 1,000-node test).
        packed = [*common, "--nodes-per-process", "5"]
        run = in_ns(ctl, *packed, "--out", str(tmp_path / "whole"), env=env)
        _, err = run.communicate(timeout=300)
        wall = time.monotonic() - t0
        assert run.returncode == 0, err
        (row,) = _rows(tmp_path / "whole")
        assert row["complete"] and row["sends"] == row["receives"] > 0, row["incomplete"]
        assert sorted(row["hosts"]) == sorted(hosts)
        assert all(len(ns) == 15 for ns in row["hosts"].values())
        assert row["processes"] == 12 and row["evaluations"] == nodes * iterations
        sim = run_one(
            RunSpec.make(nodes, "bcast", params=RunParams(until="cap", iterations=iterations))
        )
        # The same seed on sim: the same topology and learners, timing aside.
        assert abs(row["gamma"] - sim["gamma"]) <= 0.10 * sim["gamma"], (row["gamma"], sim["gamma"])
        print(
            f"60 nodes over 4 namespaced hosts, 5 a process: {wall:.1f} s wall, "
            f"gamma {row['gamma']:.1f} "
            f"(sim {sim['gamma']:.1f})"
        )
        # A second run, one node a process, in which one host agent is killed once its nodes
        # run.
        run = in_ns(ctl, *common, "--iterations", "80", "--out", str(tmp_path / "cut"), env=env)
        victim = agents[1]
        victim.wait_for("started 15 nodes", timeout=5)  # of the first run, read already
        victim.wait_for("started 15 nodes", timeout=60)  # of this one
        time.sleep(2.0)
        victim.proc.send_signal(signal.SIGKILL)
        # Its nodes end with it, while the run goes on (80 iterations: 6 s more), not at the
        # run's stop: nothing is left in its namespace but its router.
        deadline = time.monotonic() + 4.0
        while time.monotonic() < deadline:
            pids = set(ip("netns", "pids", hosts[1]).stdout.split())
            if pids <= {str(p) for p in router_pids(hosts[1])}:
                break
            time.sleep(0.1)
        else:
            raise AssertionError(f"processes left in {hosts[1]}: {pids}")
        assert run.poll() is None, "the run ended before the host's nodes did"
        _, err = run.communicate(timeout=120)
        assert run.returncode == 0, err
        (row,) = _rows(tmp_path / "cut")
        dead = row["hosts"][hosts[1]]
        assert row["dead_nodes"] == dead and len(dead) == 15, row["dead_nodes"]
        assert not row["complete"] and any("15 dead nodes" in w for w in row["incomplete"])


def _ended(proc) -> None:
    """A test's process ended by its PID, joined within a bounded time (a failed test too)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        proc.communicate(timeout=15)
    except Exception:  # noqa: BLE001 - a timeout, or pipes another reader holds
        proc.kill()
        proc.wait(timeout=15)


def _robot_forges(loc: str, user: str, password: str, stop, tried: list[str]) -> None:
    """A robot at `loc` (a node account and the swarm key, not the node master) offers under
    host b's name with 100,000 slots, and orders b's agent about, until `stop`."""
    import msgspec

    from tartarus_py.backends.zenoh.hosts import Assign
    from tartarus_py.backends.zenoh.session import client_config, open_session
    from tartarus_py.config import ZenohSettings

    key = bytes.fromhex(KEY)
    fake = Signer(key, "agent-robot", "b")
    agents: set[str] = set()
    conf = client_config(ZenohSettings(), loc, user=user, password=password)
    with open_session(conf, joining=loc) as s:
        # Where b's real agent listens: its id is in the clear in its offers.
        sub = s.declare_subscriber(
            offer_key("b"),
            lambda x: agents.add(msgspec.msgpack.decode(x.payload.to_bytes()[32:])[0]),
        )
        while not stop.is_set():
            s.put(offer_key("b"), fake.seal(Offer(name="b", slots=100_000)))
            tried.append("offer")
            for agent in list(agents - {"agent-robot"}):
                order = HostFrame(
                    "controller-x", time.time_ns() // 1000, Assign(run="bogus", nodes=[0])
                )
                s.put(f"tartarus/host/b/{agent}", fake.codec.seal(order))
                tried.append("assign")
            stop.wait(0.05)
        sub.undeclare()


def test_host_accounts_through_a_chained_authenticated_router_and_robots_cannot_forge_them(
    tmp_path, marker
):
    """The documented chained, authenticated setup works (it refused every client), host
    agents log in as host-<name>, and a robot on the chained router cannot take a host's
    place or give it orders."""
    import threading

    from test_zenoh import secure_files

    from tartarus_py.backends.zenoh.accounts import node_password

    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": KEY}
    users, master = secure_files(tmp_path)
    users.write_text(users.read_text() + "router-low:rpw\nhost-a:hapw\n")
    low_users = tmp_path / "low-users"
    low_users.write_text("host-b:hbpw\n")
    low_users.chmod(0o600)
    nodes = ["--node-accounts", "6", "--node-password-file", str(master)]
    top_args = ["--users-file", str(users), "--acl", "on", "--user", "controller", *nodes]
    uplink = ["--user", "router-low", "--password", "rpw"]
    stop, tried = threading.Event(), []
    with ExitStack() as stack:
        top = stack.enter_context(router(env, "tcp/127.0.0.1:0", *top_args))
        # Without a dictionary of its own, a router that logs in refused every client.
        alone = cli("router", "--listen", "tcp/127.0.0.1:0", "--connect", top, *uplink, env=env)
        _, err = alone.communicate(timeout=60)
        assert alone.returncode == 2 and err.count("\n") == 1 and "--users-file" in err, err
        # Rules on a chained router would deny the router it joins (zenoh names clients only).
        ruled = cli("router", "--listen", "tcp/127.0.0.1:0", "--connect", top, "--acl", "on",
                    "--users-file", str(low_users), *nodes, env=env)  # fmt: skip
        _, err = ruled.communicate(timeout=60)
        assert ruled.returncode == 2 and err.count("\n") == 1 and "router-<name>" in err, err
        low = stack.enter_context(
            router(env, "tcp/127.0.0.1:0", "--connect", top, *uplink,
                   "--users-file", str(low_users), *nodes)
        )  # fmt: skip
        robot = threading.Thread(
            target=_robot_forges,
            args=(low, "node-1", node_password("node-master-password", "node-1"), stop, tried),
        )
        robot.start()
        stack.callback(robot.join, 30)
        stack.callback(stop.set)
        hosts = []
        for name, at, pw in (("a", top, "hapw"), ("b", low, "hbpw")):
            h = Lines(
                cli("host", "--connect", at, "--slots", "3", "--name", name, "--user",
                    f"host-{name}", "--password", pw, "--node-password-file", str(master), env=env)
            )  # fmt: skip
            stack.callback(h.end)
            hosts.append(h)
        out = tmp_path / "o"
        run = cli(
            "emulate", "--backend", "zenoh", "--connect", top, "--user", "controller",
            "--password", "cpw", "--acl", "on", "--node-password-file", str(master),
            "--hosts", "2", "--nodes", "6", "--runs", "1", "--schemes", "bcast,ipkt",
            "--ipkts", "2", "--until", "cap", "--iterations", "40", "--quiet",
            "--out", str(out), env=env,
        )  # fmt: skip
        stack.callback(_ended, run)
        for h in hosts:
            h.wait_for("taken by")
        _, err = run.communicate(timeout=240)
        assert run.returncode == 0, err
        stop.set()
        robot.join(30)
        hosts[1].proc.send_signal(signal.SIGTERM)
        refused = hosts[1].wait_for("refused frames")
    rows = _rows(out)
    assert len(rows) == 2
    for r in rows:
        assert r["complete"], r["incomplete"]
        assert r["hosts"] == {"a": [0, 1, 2], "b": [3, 4, 5]} or r["hosts"] == {
            "b": [0, 1, 2],
            "a": [3, 4, 5],
        }, r["hosts"]
    assert tried.count("offer") >= 10 and tried.count("assign") >= 10, Counter(tried)
    assert "host-mac" in refused, refused  # the robot's orders, opened and refused by b
    print(f"host plane: {len(tried)} forged frames from a robot, 0 taken ({refused})")
