"""Packed node processes (backends/zenoh/pack.py, --nodes-per-process): the ids each process
hosts, the router rules of a pack's account, a packed run against sim, and bad input."""

from __future__ import annotations

import queue
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_zenoh import _emulate, _rows, gamma_agrees_with_sim, router

from tartarus_py.backends.zenoh.accounts import node_acl, pack_account
from tartarus_py.backends.zenoh.pack import pack_ranges
from tartarus_py.backends.zenoh.session import client_config, open_session
from tartarus_py.cli import main
from tartarus_py.config import ZenohSettings


@given(st.integers(0, 3000), st.integers(1, 1000))
def test_packs_host_every_node_once_in_consecutive_blocks_of_at_most_k(nodes, k):
    ranges = pack_ranges(nodes, k)
    ids = [i for a, b in ranges for i in range(a, b + 1)]
    assert ids == list(range(nodes))  # each node once, in order
    assert all(1 <= b - a + 1 <= k for a, b in ranges)
    assert all(b - a + 1 == k for a, b in ranges[:-1])  # only the last holds the rest
    assert len(ranges) == -(-nodes // k)


def _puts(acl: dict, user: str) -> set[str]:
    """The keys `user` may put on, by the rules `acl` gives its policy."""
    (policy,) = [p for p in acl["policies"] if p["id"] == f"p-{user}"]
    rules = {r["id"]: r for r in acl["rules"]}
    return {
        k
        for rid in policy["rules"]
        if rules[rid]["flows"] == ["ingress"] and rules[rid]["messages"] == ["put"]
        for k in rules[rid]["key_exprs"]
    }


def test_a_packs_account_may_put_as_exactly_the_ids_it_hosts():
    z = ZenohSettings()
    pack = pack_account(z, 10, 12)
    assert pack == "node-10..12" and pack_account(z, 7, 7) == "node-7"  # one node: its own
    acl = node_acl("controller", [pack, "node-7", "node-12..10"], "node")
    senders = {k.rsplit("/", 1)[1] for k in _puts(acl, pack)}
    assert senders == {"10", "11", "12"}
    assert {k.rsplit("/", 1)[1] for k in _puts(acl, "node-7")} == {"7"}
    # a reversed range is no pack: an account with no rights of a node (a guest)
    assert not any(p["id"] == "p-node-12..10" for p in acl["policies"])


@pytest.mark.slow
def test_a_packed_process_cannot_put_on_the_keys_of_ids_it_does_not_host(tmp_path, marker):
    _, env = marker
    users = tmp_path / "users"
    users.write_text("controller:cpw\nnode-2..3:ppw\n")
    users.chmod(0o600)
    got: queue.SimpleQueue = queue.SimpleQueue()
    with router(env, "tcp/127.0.0.1:0", "--users-file", str(users), "--acl", "on",
                "--user", "controller") as loc:  # fmt: skip
        z = ZenohSettings()

        def session(user, password):
            return open_session(client_config(z, loc, user=user, password=password), joining=loc)

        with session("controller", "cpw") as ctl, session("node-2..3", "ppw") as pack:
            sub = ctl.declare_subscriber("tartarus/r1/**", lambda s: got.put(str(s.key_expr)))
            time.sleep(0.3)
            allowed = ["tartarus/r1/status/2", "tartarus/r1/status/3", "tartarus/r1/node/0/rx/3"]
            denied = ["tartarus/r1/status/1", "tartarus/r1/status/4", "tartarus/r1/node/0/rx/4",
                      "tartarus/r1/report/1", "tartarus/r1/ctl"]  # fmt: skip
            for key in allowed + denied:
                pack.put(key, b"x")
            time.sleep(0.5)
            sub.undeclare()
    keys = set()
    while not got.empty():
        keys.add(got.get())
    assert keys == set(allowed)


@pytest.mark.slow
def test_a_packed_swarm_agrees_with_sim_and_each_node_keeps_its_own_accounts(tmp_path, marker):
    _, env = marker
    cap = ["--nodes", "20", "--runs", "3", "--ipkts", "2", "--until", "cap", "--iterations", "40"]
    # The hello window test_zenoh's γ agreement gives both backends, for its reasons: at the
    # default 10 ms a busy CI machine made replies late and iPkt γ 18 % low.
    window = ["--hello-timeout", "0.3"]
    rc, err = _emulate(env, tmp_path / "o", *cap, *window, "--nodes-per-process", "7")
    assert rc == 0, err
    rows = _rows(tmp_path / "o")
    for scheme, x in (("bcast", 0), ("ipkt", 2)):
        zen = [r for r in rows if r["scheme"] == scheme]
        assert len(zen) == 3 and all(r["processes"] == 3 for r in zen)  # 7 + 7 + 6
        assert all(r["complete"] and r["sends"] == r["receives"] for r in zen)
        assert all(r["evaluations"] == 20 * 40 and r["reports_missing"] == [] for r in zen)
        sim = gamma_agrees_with_sim(zen, scheme, x)
        assert set(zen[0]) == set(sim[0]) and sim[0]["processes"] == 0


@pytest.mark.parametrize(
    "args, said",
    [
        (["--nodes-per-process", "0"], "--nodes-per-process"),
        (["--nodes", "20,40", "--nodes-per-process", "30"], "above the 20 nodes"),
        (["--nodes-per-process", "5", "--join", "1"], "--join 1"),
        (["--backend", "sim", "--nodes-per-process", "5"], "needs --backend zenoh"),
    ],
)
def test_bad_packing_is_one_line_and_exit_2(args, said, capsys, tmp_path):
    base = ["emulate", "--runs", "1", "--out", str(tmp_path / "o")]
    if "--backend" not in args:
        base += ["--backend", "zenoh"]
    assert main([*base, *args]) == 2
    err = capsys.readouterr().err.strip()
    assert said in err and "\n" not in err, err
    assert not (tmp_path / "o").exists()
