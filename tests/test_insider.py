"""The insider suite: a compromised robot, logged in as a real node account with the swarm key
and the run key (it fetches the spec as any node does), attacks a real run of real processes
over loopback (docs/zenoh.md, "Frames and identities").

Each attack is refused and counted under its reason. One that a node account can only cost
a run (a report it makes up for its own node, which disagrees with the honest one) marks that
row incomplete, naming the node; every other leaves the run complete with the honest figures.
"""

from __future__ import annotations

import queue
from collections import Counter

import msgspec
import pytest
import zenoh
from conftest import cli
from test_zenoh import _rows, _wait_alive, router, secure_files

from tartarus_py.backends.zenoh.accounts import node_password
from tartarus_py.backends.zenoh.control import ControlEnvelope, Leave, Report, Shares
from tartarus_py.backends.zenoh.join import ask, claim_id, fetch_spec
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import ZenohError, client_config, open_session
from tartarus_py.config import ZenohSettings
from tartarus_py.core.codec import Codec, run_key
from tartarus_py.core.record import NodeReport
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.experiments import resolve
from tartarus_py.experiments.orgate.experiment import OrGateSharing, ipkt_hosts
from tartarus_py.ipm.host import max_hops
from tartarus_py.ipm.ipkt import IPkt, Payload, Program
from tartarus_py.ipm.messages import Hello, Migrate

pytestmark = pytest.mark.slow

KEY = "5a" * 32
NODES, ME = 4, 1  # the insider holds node 1's account


class Insider:
    """Node ME's account, the swarm key and the run key: signs what it likes on ME's keys."""

    def __init__(self, session, watcher, run: str, loc: str) -> None:
        self.s, self.keys = session, Keys(run)
        spec = fetch_spec(session, bytes.fromhex(KEY), self.keys, loc, 5.0)
        key = run_key(bytes.fromhex(KEY), run, spec.nonce)
        exp = resolve(spec.experiment, bytes(spec.spec))  # as any node rebuilds the run
        self.first_host = ipkt_hosts(exp.run_spec, RunSeeds(exp.plan.run_seed, NODES))[0]
        self.data = OrGateSharing.wire.codec(key)
        self.codecs = {
            c: Codec(key, ControlEnvelope, channel=c.encode()) for c in ("status", "report", "topo")
        }
        self.data_seq = 10**12  # ahead of the honest node's data frames (it costs ME only)
        self.tried: list[str] = []
        self.seq = self._honest_seq(watcher)

    def _honest_seq(self, watcher) -> int:
        """The number the honest node ME signs with now (the insider is on that robot)."""
        got: queue.SimpleQueue = queue.SimpleQueue()
        sub = watcher.declare_subscriber(
            self.keys.status(ME), lambda x: got.put(x.payload.to_bytes())
        )
        try:
            return self.codecs["status"].decode(got.get(timeout=10)).seq
        finally:
            sub.undeclare()

    def put(self, name: str, channel: str, body: bytes) -> None:
        """Sign `body` (an encoded ControlEnvelope) and put it on ME's key of `channel`."""
        self.tried.append(name)
        key = self.keys.status(ME) if channel == "status" else self.keys.report(ME)
        frame = self.codecs[channel].mac(body) + body
        self.s.put(key, frame, congestion_control=zenoh.CongestionControl.BLOCK)

    def frames(self, name: str, dst: int, frames: list[bytes]) -> None:
        """Data frames into node `dst`'s inbox, as ME (the ACL lets ME put there)."""
        self.tried += [name] * len(frames)
        for f in frames:
            self.s.put(self.keys.rx(dst, ME), f, congestion_control=zenoh.CongestionControl.BLOCK)

    def topology(self) -> tuple[int, set[int]]:
        """The newest epoch the controller has published and ME's neighbours in it (ME may
        ask for its own share)."""
        for frame in ask(self.s, self.keys.topo(ME), None, 5.0):
            msg = self.codecs["topo"].decode(frame).msg
            if isinstance(msg, Shares) and msg.shares:
                newest = max(msg.shares, key=lambda e: e.epoch)
                return newest.epoch, set(newest.nbrs)
        raise AssertionError("no topology answer")

    def migrate(self, name: str, dst: int, epoch: int, ipkts: list[IPkt]) -> None:
        """iPkts into neighbour `dst`'s inbox, signed as ME in `epoch` (they pass the link
        checks: only the host's own checks stand in their way)."""
        frames = []
        for ipkt in ipkts:
            self.data_seq += 1
            frames.append(self.data.encode(ME, Migrate(ipkt=ipkt), epoch, self.data_seq, dst))
        self.frames(name, dst, frames)

    def envelope(self, msg, seq: int | None = None) -> bytes:
        """A well-formed envelope of `msg` (a dict or a struct, encoded as is)."""
        self.seq += 1
        return msgspec.msgpack.encode([ME, self.seq if seq is None else seq, msg])


def _nested(depth: int) -> bytes:
    """msgpack of {"x": {"x": ... 0}} `depth` deep, written out (an encoder would recurse)."""
    return b"\x81\xa1x" * depth + b"\x00"


def _report(**changes) -> Report:
    """A report as node ME, any values (encoding checks nothing: the receiver must)."""
    fields = dict(node=ME, by_kind={}, evaluations=0, migrations=0, hello_rounds=0)
    fields.update(undeliverable=0, rejected={})
    return Report(report=NodeReport(**{**fields, **changes}))


def _run(env, loc, users, master, out, *extra):
    return cli(
        "emulate", "--backend", "zenoh", "--connect", loc, "--user", "controller",
        "--password", "cpw", "--node-password-file", str(master), "--acl", "on",
        "--nodes", str(NODES), "--schemes", "ipkt", "--ipkts", "1", "--runs", "1",
        "--until", "cap", "--iterations", "80", "--period", "0.05", "--quiet",
        "--out", str(out), *extra, env=env,
    )  # fmt: skip


@pytest.mark.serial  # the run must be complete: beside other tests it fell 8-10 iterations behind
def test_a_compromised_node_cannot_crash_falsify_or_stall_a_run(tmp_path, marker):
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": KEY}
    users, master = secure_files(tmp_path)
    acl = ["--users-file", str(users), "--acl", "on", "--user", "controller"]
    acl += ["--node-accounts", str(NODES), "--node-password-file", str(master)]
    z = ZenohSettings()
    tried: list[str] = []
    with router(env, "tcp/127.0.0.1:0", *acl) as loc:
        me = node_password("node-master-password", f"node-{ME}")
        with (
            open_session(client_config(z, loc, user=f"node-{ME}", password=me), joining=loc) as s,
            open_session(
                client_config(z, loc, user="controller", password="cpw"), joining=loc
            ) as w,
        ):
            # Run A: attacks the checks refuse; the row is the honest run's.
            proc = _run(env, loc, users, master, tmp_path / "a")
            evil = Insider(s, w, _wait_alive(w, NODES), loc)
            head = b"\x93" + msgspec.msgpack.encode(ME) + msgspec.msgpack.encode(evil.seq + 50)
            body = head + b"\x82\xa4type\xa6report\xa6report" + _nested(3000)
            evil.put("a report nested 3,000 deep", "report", body)
            for t in (-1e300, float("nan"), float("inf")):
                msg = {
                    "type": "status",
                    "node": ME,
                    "t": t,
                    "solved": True,
                    "residents": 0,
                    "done": False,
                }
                evil.put(f"a status at t = {t}", "status", evil.envelope(msg))
            msg = {
                "type": "status",
                "node": ME,
                "t": 1e9,
                "solved": True,
                "residents": 0,
                "done": False,
            }
            evil.put("a status from the far future", "status", evil.envelope(msg))
            for other in (0, NODES - 1):  # it leaves as another node: nobody dies of it
                leave = Leave(node=other, reason="forged")
                evil.put("a leave signed for another node", "status", evil.envelope(leave))
            for bad in ({"lineage_dropped": "x"}, {"lineage": [[0.0, "not-hex", None, "own"]]}):
                evil.put(
                    f"a report with result {bad}", "report", evil.envelope(_report(result=bad))
                )
            future = [
                evil.data.encode(ME, Hello(seq=k), epoch=10**9 + k, seq=10**15 + k)
                for k in range(500)
            ]
            evil.frames("a signed frame from a far-future epoch", 0, future)
            # iPkts the run never launched, copies of its own, and paths 200,000 hosts long.
            epoch, nbrs = evil.topology()
            assert nbrs, "node ME has no neighbour in the newest epoch"
            dst = min(nbrs)
            fake = Program(name="x", version="1", source="", sha256="0" * 64)
            cargo = Payload(weights=[0.0] * 13, fitness=0.0)
            new_ids = [IPkt(id=k, program=fake, payload=cargo, visited=[ME, dst], hops=1,
                            born=0.0) for k in range(1, 801)]  # fmt: skip
            # Half from a host it did not start at, half along a path the checks cannot
            # fault (from its first host, through ME): refused for its code, at the door.
            starts = [dst] * 50 + [evil.first_host] * 50
            copies = [IPkt(id=0, program=fake, payload=cargo, visited=[start, ME, dst], hops=2,
                           born=0.0) for start in starts]  # fmt: skip
            long = [*range(NODES)] * 50_000
            walks = [IPkt(id=0, program=fake, payload=cargo, visited=[*long[: 200_000 - 1], ME,
                          dst][-200_000:], hops=199_999, born=0.0)] * 20  # fmt: skip
            evil.migrate("an iPkt the run never launched", dst, epoch, new_ids)
            evil.migrate("a copy of the run's iPkt", dst, epoch, copies)
            evil.migrate("an iPkt with a path of 200,000 hosts", dst, epoch, walks)
            strangers = sorted(set(range(NODES)) - nbrs - {ME})
            for other in strangers:  # frames to a node ME is not linked to, in a real epoch
                hello = [
                    evil.data.encode(ME, Hello(seq=k), epoch, 10**14 + k, other)
                    for k in range(1, 101)
                ]
                evil.frames("a frame to a node it is not linked to", other, hello)
            _, err = proc.communicate(timeout=180)
            assert proc.returncode == 0, err
            tried += evil.tried
            (row,) = _rows(tmp_path / "a")
            assert row["complete"], row["incomplete"]
            assert row["evaluations"] == NODES * 80 and row["dead_nodes"] == []
            r = row["rejected"]
            assert r.get("control-schema", 0) >= 1 + 3, r  # the nesting; -1e300, NaN, inf
            assert r.get("status-time", 0) >= 1 and r.get("report-invalid", 0) >= 2, r
            assert r.get("status-source", 0) >= 2, r  # the leaves for others
            assert r.get("epoch-future", 0) == 500, r  # not the run's losses: still complete
            # Refused at the door, before a frame counts as received: one not of the run, or
            # (a path the checks cannot fault, to the iPkt's first host) code it does not trust.
            ipkt = ("ipkt-id", "ipkt-duplicate", "ipkt-visited", "untrusted", "payload")
            assert r.get("ipkt-id", 0) == 800, r
            assert sum(r.get(k, 0) for k in ipkt) == 920, r  # every forged iPkt refused
            assert row["ipkts"] == 1 and row["migrations"] <= max_hops(80), row["migrations"]
            assert r.get("not-a-neighbour", 0) == 100 * len(strangers), r

            # Run B: a report it makes up for its own node, counters inflated: it can cost
            # this run (the row is incomplete, node named), never falsify it.
            proc = _run(env, loc, users, master, tmp_path / "b")
            evil = Insider(s, w, _wait_alive(w, NODES), loc)
            kinds = {"controller": [1, 4 * 10**12, 100, 10**15]}
            evil.put("made-up counters", "report", evil.envelope(_report(by_kind=kinds)))
            _, err = proc.communicate(timeout=180)
            assert proc.returncode == 0, err
            tried += evil.tried
            (row,) = _rows(tmp_path / "b")
            assert not row["complete"]
            assert f"report of node {ME} refused: two different reports" in row["incomplete"]
            assert row["receives"] < 10**9  # the honest report's figures, not the made-up
    print(f"insider: {len(set(tried))} kinds of attack, {len(tried)} tries, 0 succeeded")


def test_a_join_slot_is_claimed_only_by_the_account_of_its_id(tmp_path, marker):
    """An observer or another node's account held every --join slot, so the robot it was
    kept for was told that no run waited: now a claim's id is its router account's."""
    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": KEY}
    users, master = secure_files(tmp_path)
    acl = ["--users-file", str(users), "--acl", "on", "--user", "controller"]
    acl += ["--node-accounts", "3", "--node-password-file", str(master)]
    z, swarm = ZenohSettings(), bytes.fromhex(KEY)
    tried = []
    with router(env, "tcp/127.0.0.1:0", *acl) as loc:

        def session(user, password):
            return open_session(client_config(z, loc, user=user, password=password), joining=loc)

        one = node_password("node-master-password", "node-1")
        launcher = cli(
            "emulate", "--backend", "zenoh", "--connect", loc, "--user", "controller",
            "--password", "cpw", "--node-password-file", str(master), "--acl", "on",
            "--nodes", "3", "--join", "1", "--schemes", "bcast", "--runs", "1", "--until",
            "cap", "--iterations", "20", "--quiet", "--out", str(tmp_path / "o"), env=env,
        )  # fmt: skip
        joiner = None
        try:
            line = launcher.stderr.readline()
            assert "waits for 1 node" in line, line
            run = line.split("run ")[1].split()[0]
            keys, rejected = Keys(run), Counter()
            with session("watcher", "wpw") as watcher, session("node-1", one) as node1:
                for who, s in (("an observer", watcher), ("node 1's account", node1)):
                    for want in (2, -1):
                        tried.append(f"{who} claims {'slot 2' if want == 2 else 'any slot'}")
                        with pytest.raises(ZenohError, match="binds ids|did not answer"):
                            claim_id(s, swarm, keys, want, rejected)
            two = node_password("node-master-password", "node-2")
            joiner = cli("node", "--connect", loc, "--user", "node-2", "--password", two, env=env)
            assert joiner.stdout.readline().strip() == f"tartarus node: joined run {run} as node 2"
            _, err = launcher.communicate(timeout=120)
            assert launcher.returncode == 0, err
            joiner.communicate(timeout=30)
        finally:
            for p in (launcher, joiner):
                if p is not None and p.poll() is None:
                    p.kill()
                    p.communicate()
    (row,) = _rows(tmp_path / "o")
    assert row["complete"] and row["evaluations"] == 3 * 20, row["incomplete"]
    assert row["rejected"].get("join-unbound", 0) == 2  # the two claims of any slot
    print(f"insider (joins): {len(set(tried))} kinds of attack, {len(tried)} tries, 0 succeeded")
