"""Joining a run from elsewhere (tartarus_py/backends/zenoh/join.py): the controller's book of
the ids it keeps for nodes that join, as pure logic; and what a node takes from the
controller's answers (every reply, the signed one, a clock close enough)."""

import functools

import pytest
import zenoh

from tartarus_py.backends.zenoh.control import PROTOCOL, Join, Refused, Slot
from tartarus_py.backends.zenoh.join import JoinSlots
from tartarus_py.backends.zenoh.session import ZenohError

join_now = functools.partial(Join, protocol=PROTOCOL)  # a join in this version's protocol

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow


def test_a_joiner_gets_a_free_kept_id_and_a_second_cannot_take_it():
    book = JoinSlots("r1", nodes=5, join=2)  # ids 3 and 4 wait for nodes from elsewhere
    assert book.answer(join_now(node=-1, claim=False), alive={0, 1, 2}) == Slot(run="r1", node=-1)
    assert book.answer(join_now(node=-1, claim=True), alive={0, 1, 2}) == Slot(run="r1", node=3)
    # Claimed but not yet alive: the next one gets the other id, then there is none.
    assert book.answer(join_now(node=-1, claim=True), alive={0, 1, 2}) == Slot(run="r1", node=4)
    refused = book.answer(join_now(node=-1, claim=True), alive={0, 1, 2})
    assert isinstance(refused, Refused) and "no free place" in refused.reason
    assert book.answer(join_now(node=-1, claim=False), alive={0, 1, 2}) is None  # no longer waits


def test_claims_of_ids_that_are_alive_started_here_or_out_of_the_run_are_refused():
    book = JoinSlots("r1", nodes=5, join=2)
    for node, why in ((3, "alive already"), (1, "alive already"), (2, "started by its controller")):
        answer = book.answer(join_now(node=node, claim=True), alive={0, 1, 3})
        assert isinstance(answer, Refused) and why in answer.reason, (node, answer)
    answer = book.answer(join_now(node=9, claim=True), alive=set())
    assert isinstance(answer, Refused) and "not in run r1 (0..4)" in answer.reason
    assert book.answer(join_now(node=4, claim=True), alive={0, 1, 3}) == Slot(run="r1", node=4)


def test_once_the_run_has_started_nobody_joins():
    book = JoinSlots("r1", nodes=3, join=1)
    book.close()
    assert book.answer(join_now(node=-1, claim=False), alive=set()) is None
    answer = book.answer(join_now(node=2, claim=True), alive=set())
    assert isinstance(answer, Refused) and "has started" in answer.reason


def test_under_way_only_a_dead_kept_id_comes_back_and_only_so_often():
    """Issue 22: a robot that lost its brick frees its id; it may claim it again while the
    run is under way, MAX_REJOINS times, never an id the controller started or a live one,
    and not once the run is ending."""
    from tartarus_py.backends.zenoh.join import MAX_REJOINS

    book = JoinSlots("r1", nodes=4, join=2)  # slots 2 and 3
    alive = {0, 1, 2, 3}
    book.close()
    claim = lambda node, dead: book.answer(join_now(node=node, claim=True), alive, dead)  # noqa: E731
    assert book.answer(join_now(node=-1, claim=False), alive, ()) is None  # nobody to take back
    for node, dead, why in (
        (3, (), "alive already"),
        (0, (0,), "started by its controller"),
        (-1, (0,), "has started"),
    ):
        answer = claim(node, dead)
        assert isinstance(answer, Refused) and why in answer.reason, (node, answer)
    assert book.answer(join_now(node=-1, claim=False), alive, (3,)) == Slot(run="r1", node=-1)
    assert claim(3, (3,)) == Slot(run="r1", node=3, late=True)
    assert "being joined" in claim(3, (3,)).reason  # one claim at a time
    assert book.arrived(3) and not book.arrived(3)  # a rejoin, once
    for _ in range(MAX_REJOINS - 1):
        book.claims.clear()  # as if CLAIM_S had passed
        assert claim(-1, (3,)) == Slot(run="r1", node=3, late=True)
    book.claims.clear()
    assert f"come back {MAX_REJOINS} times" in claim(3, (3,)).reason
    assert claim(2, (2,)) == Slot(run="r1", node=2, late=True)
    book.claims.clear()
    book.over = True
    assert "is ending" in claim(2, (2,)).reason
    assert book.answer(join_now(node=-1, claim=False), alive, (2,)) is None


def test_before_go_a_claim_is_no_rejoin():
    book = JoinSlots("r1", nodes=2, join=1)
    assert book.answer(join_now(node=1, claim=True), alive={0}) == Slot(run="r1", node=1)
    assert not book.arrived(1)


# --- what a node takes from the controller's answers ---------------------------------------


class _Reply:
    def __init__(self, frame):
        self.ok = type("Sample", (), {"payload": type("P", (), {"to_bytes": lambda _s: frame})()})()


class _Session:
    """Answers every query with the given frames, in order (what `ask` collects)."""

    def __init__(self, *frames):
        self.frames = frames
        self.asked = []

    def get(self, key, **kw):
        self.asked.append((key, kw))
        return [_Reply(f) for f in self.frames]


def _spec(key, run, clock, src=None):
    import msgspec

    from tartarus_py.backends.zenoh.control import CONTROLLER, ControlEnvelope, Spec, spec_codec

    spec = Spec(
        experiment="orgate", spec=msgspec.Raw(b"\x80"), nodes=2, nonce=b"n" * 16, clock=clock
    )
    return spec_codec(key, run).seal(ControlEnvelope(CONTROLLER if src is None else src, 1, spec))


KEY = b"\x22" * 32


def test_a_forged_reply_cannot_hide_the_controllers_spec():
    """Every reply is kept (no consolidation, every queryable asked): the forged ones, before
    or after, are counted and skipped."""
    import time

    from tartarus_py.backends.zenoh.join import fetch_spec
    from tartarus_py.backends.zenoh.keys import Keys

    k = Keys("r1")
    good = _spec(KEY, "r1", time.time())
    forged = (
        b"\x00" * 40,
        _spec(b"\x33" * 32, "r1", 0.0),
        _spec(KEY, "r2", 0.0),
        _spec(KEY, "r1", 0.0, src=3),
    )
    for frames in ((*forged, good), (good, *forged)):
        s = _Session(*frames)
        assert fetch_spec(s, KEY, k, "tcp/x:1", 1.0).nonce == b"n" * 16
        ((_, kw),) = s.asked
        assert kw["consolidation"] == zenoh.ConsolidationMode.NONE
        assert kw["target"] == zenoh.QueryTarget.ALL
    with pytest.raises(ZenohError, match="refused"):
        fetch_spec(_Session(*forged), KEY, k, "tcp/x:1", 1.0)  # another run's, another key's


def test_a_spec_signed_by_the_controller_in_another_protocol_names_the_version():
    """A controller of another version signs a spec this node cannot decode: a genuine frame
    (the MAC holds) of another schema, said as such rather than as a wrong swarm key."""
    import msgspec

    from tartarus_py.backends.zenoh.control import CONTROLLER, Spec, spec_codec
    from tartarus_py.backends.zenoh.join import fetch_spec
    from tartarus_py.backends.zenoh.keys import Keys

    class NewerSpec(Spec, frozen=True, tag="spec"):
        region: str = "lab"  # a field this version's Spec does not have

    class NewerEnvelope(msgspec.Struct, frozen=True, array_like=True):
        src: int
        seq: int
        msg: NewerSpec

    newer = NewerSpec(experiment="orgate", spec=msgspec.Raw(b"\x80"), nodes=2, nonce=b"n" * 16)
    frame = spec_codec(KEY, "r1").seal(NewerEnvelope(CONTROLLER, 1, newer))
    with pytest.raises(
        ZenohError, match=f"another protocol of tartarus-py than this node's {PROTOCOL}"
    ):
        fetch_spec(_Session(frame), KEY, Keys("r1"), "tcp/x:1", 1.0)


def test_a_node_whose_clock_is_off_the_controllers_is_refused_in_one_line():
    import time

    from tartarus_py.backends.zenoh.join import fetch_spec
    from tartarus_py.backends.zenoh.keys import Keys

    k = Keys("r1")
    off = _Session(_spec(KEY, "r1", time.time() + 5.0))
    with pytest.raises(ZenohError, match=r"clock is [45]\.\d+ s behind .*at most 0\.5 s apart"):
        fetch_spec(off, KEY, k, "tcp/x:1", 1.0, max_skew=0.5)
    assert fetch_spec(off, KEY, k, "tcp/x:1", 1.0, max_skew=0.0)  # 0: not checked
    assert fetch_spec(_Session(_spec(KEY, "r1", time.time())), KEY, k, "e", 1.0, max_skew=0.5)


def test_a_robot_started_before_its_run_waits_for_it_and_joins(tmp_path, marker):
    """It exited at once with 'no run waits' before; it now asks again for --launch-timeout."""
    import json

    from conftest import cli
    from test_zenoh import router

    _, env = marker
    env = {**env, "TARTARUS_SWARM_KEY": "cd" * 32}
    with router(env) as loc:
        early = cli("node", "--connect", loc, "--launch-timeout", "60", env=env)
        alone = cli("node", "--connect", loc, "--launch-timeout", "1", env=env)
        _, err = alone.communicate(timeout=30)
        assert alone.returncode == 2 and err.count("\n") == 1 and "after 1 s" in err, err
        try:
            launcher = cli(
                "emulate", "--backend", "zenoh", "--connect", loc, "--nodes", "3", "--join", "1",
                "--schemes", "bcast", "--runs", "1", "--until", "cap", "--iterations", "20",
                "--quiet", "--out", str(tmp_path / "o"), env=env,
            )  # fmt: skip
            _, err = launcher.communicate(timeout=120)
            assert launcher.returncode == 0, err
            out, err = early.communicate(timeout=30)
            assert "joined run" in out and "as node 2" in out, (out, err)
        finally:
            for p in (early, alone):
                if p.poll() is None:
                    p.kill()
                    p.communicate()
    (row,) = [json.loads(x) for x in (tmp_path / "o" / "runs.jsonl").read_text().splitlines()]
    assert row["complete"] and row["evaluations"] == 3 * 20, row["incomplete"]
