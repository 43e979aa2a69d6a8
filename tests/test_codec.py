import math

import msgspec
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.core.codec import MAC_SIZE, Codec, Rejected
from tartarus_py.core.wire import Envelope, Wire
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.experiments.robots.experiment import LearningRobots
from tartarus_py.ipm.ipkt import IPkt, Payload
from tartarus_py.ipm.messages import Hello, HelloReply, Migrate
from tartarus_py.ipm.registry import ProgramRegistry

KEY = b"k" * 32
codec = OrGateSharing.wire.codec(KEY)
PROGRAM = ProgramRegistry.builtin().program("conscientious")

floats = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
payloads = st.builds(Payload, weights=st.lists(floats, min_size=1, max_size=40), fitness=floats)
ipkts = st.builds(
    IPkt,
    id=st.integers(0, 2**31),
    program=st.just(PROGRAM),
    payload=payloads,
    visited=st.lists(st.integers(0, 2**31), min_size=1, max_size=50),
    hops=st.integers(0, 10**6),
    born=floats,
)
messages = st.one_of(
    st.builds(Controller, payload=payloads),
    st.builds(Hello, seq=st.integers(0, 2**62)),
    st.builds(HelloReply, seq=st.integers(0, 2**62)),
    st.builds(Migrate, ipkt=ipkts),
)


@given(
    src=st.integers(0, 2**31),
    epoch=st.integers(0, 2**62),
    seq=st.integers(1, 2**62),
    dst=st.integers(-1, 2**31),
    msg=messages,
)
def test_round_trip(src, epoch, seq, dst, msg):
    frame = codec.encode(src, msg, epoch, seq, dst)
    assert codec.decode(frame) == Envelope(src, epoch, seq, dst, msg)


@given(msg=messages, data=st.data())
def test_any_flipped_bit_is_rejected(msg, data):
    frame = bytearray(codec.encode(3, msg))
    i = data.draw(st.integers(0, len(frame) - 1))
    frame[i] ^= 1 << data.draw(st.integers(0, 7))
    with pytest.raises(Rejected) as exc:
        codec.decode(bytes(frame))
    assert exc.value.reason == "mac"


@given(msg=messages, data=st.data())
def test_truncated_frames_are_rejected(msg, data):
    frame = codec.encode(3, msg)
    cut = data.draw(st.integers(0, len(frame) - 1))
    with pytest.raises(Rejected) as exc:
        codec.decode(frame[:cut])
    assert exc.value.reason in ("short", "mac")


def test_forged_with_another_key_is_rejected():
    forged = OrGateSharing.wire.codec(b"x" * 32).encode(1, Hello(seq=1))
    with pytest.raises(Rejected, match="mac"):
        codec.decode(forged)


def _signed(body: bytes) -> bytes:
    import hmac

    return hmac.digest(KEY, b"\x04data" + body, "sha256") + body


def test_a_frame_is_valid_on_its_own_channel_only():
    """The MAC covers the channel: a data frame replayed as control (or the reverse), or one
    of another run's key, is a MAC rejection."""
    from tartarus_py.backends.zenoh.control import Channels, Stop
    from tartarus_py.core.codec import run_key

    k1, k2 = run_key(KEY, "r-1", b"n" * 16), run_key(KEY, "r-1", b"m" * 16)
    assert k1 != k2 and k1 != run_key(KEY, "r-2", b"n" * 16)  # run id and nonce both count
    a = Channels(k1, 2**31)
    stop = a.seal("ctl", Stop())
    counts: dict = __import__("collections").Counter()
    assert Channels(k1, 0).open("ctl", stop, counts).msg == Stop()
    for channel in ("topo", "status", "report"):
        assert Channels(k1, 0).open(channel, stop, counts) is None
    assert Channels(k2, 0).open("ctl", stop, counts) is None  # another run
    assert counts["control-mac"] == 4
    data = OrGateSharing.wire.codec(k1)
    with pytest.raises(Rejected, match="mac"):
        data.decode(stop)
    with pytest.raises(Rejected, match="mac"):
        Codec(k1, Envelope, channel=b"ctl").decode(data.encode(1, Hello(seq=1)))


def test_a_control_frame_is_taken_once_and_only_from_its_sender():
    from collections import Counter

    from tartarus_py.backends.zenoh.control import Beat, Channels

    controller, node = Channels(KEY, 2**31), Channels(KEY, 5)
    beat = controller.seal("ctl", Beat())
    counts: Counter = Counter()
    assert node.open("ctl", beat, counts) is not None
    assert node.open("ctl", beat, counts) is None  # the same frame again: a replay
    assert counts == {"control-replay": 1}
    assert node.open("ctl", node.seal("ctl", Beat()), counts) is None  # a node as controller
    assert counts["control-source"] == 1


def _frame(msg: dict, head: tuple = (1, 0, 1, -1)) -> bytes:
    """An envelope body by hand: [src, epoch, seq, dst, msg]."""
    return msgspec.msgpack.encode([*head, msg])


HELLO = {"type": "hello", "seq": 1}


@pytest.mark.parametrize(
    "body",
    [
        b"\xc1",  # not msgpack
        _frame({"type": "nope"}),  # unknown message tag
        _frame({"type": "hello", "seq": -1}),  # out of range
        _frame({"type": "hello", "seq": 1, "extra": 2}),  # unknown field
        _frame({"type": "ctl", "payload": {"weights": [], "fitness": 1.0}}),
        _frame({"type": "ctl", "payload": {"weights": [1.0], "fitness": math.nan}}),
        _frame({"type": "ctl", "payload": {"weights": [1.0, math.nan, 2.0], "fitness": 1.0}}),
        _frame({"type": "ctl", "payload": {"weights": [math.inf, -math.inf], "fitness": 1.0}}),
        _frame(HELLO, (1, 0, 0, -1)),  # frame number 0: none is ever sent
        _frame(HELLO, (1, 0, 1, -2)),  # an addressee that is no node
        _frame(HELLO, (1, 0)),  # the envelope of an older version, without seq and dst
        msgspec.msgpack.encode({"__reduce__": "os.system"}),
    ],
)
def test_validly_signed_garbage_is_a_schema_rejection(body):
    """Even a frame with a good MAC is only ever parsed into the message schemas."""
    with pytest.raises(Rejected) as exc:
        codec.decode(_signed(body))
    assert exc.value.reason == "schema"


def test_frame_layout_and_short_frames():
    frame = codec.encode(0, Hello(seq=7))
    assert len(frame) > MAC_SIZE
    with pytest.raises(Rejected, match="short"):
        codec.decode(frame[:MAC_SIZE])


@given(key=st.binary(min_size=16, max_size=200), body=st.binary(max_size=3000))
def test_mac_is_standard_hmac_sha256(key, body):
    """The precomputed-state MAC gives RFC 2104 HMAC-SHA256's bytes, so other implementations
    (a robot's own code) can check our frames."""
    import hmac

    assert Codec(key, Envelope).mac(body) == hmac.digest(key, body, "sha256")
    # with a channel, the same HMAC over its length, its name, then the body
    assert Codec(key, Envelope, channel=b"ctl").mac(body) == hmac.digest(
        key, b"\x03ctl" + body, "sha256"
    )


def test_weak_key_is_refused():
    with pytest.raises(ValueError):
        Codec(b"short", Envelope)


def test_a_node_decodes_only_its_own_experiments_messages():
    """An OR-gate node refuses a validly signed antibody broadcast: each experiment's wire is
    its own union, so a frame of another experiment is a schema rejection, never a message."""
    from tartarus_py.experiments.robots.node import Antibodies

    robots = LearningRobots.wire.codec(KEY)
    frame = robots.encode(1, Antibodies(items=[Payload(weights=[0.1], fitness=1.0)]))
    assert type(robots.decode(frame).msg) is Antibodies
    with pytest.raises(Rejected) as exc:
        codec.decode(frame)
    assert exc.value.reason == "schema"


def test_a_wire_counts_each_message_under_its_kind():
    assert OrGateSharing.wire.kinds == ("controller", "hello", "hello-reply", "ipkt-migration")
    with pytest.raises(TypeError, match="kind"):
        Wire(Envelope)


def test_an_oversize_frame_is_refused_before_its_mac_or_a_byte_of_it_is_read():
    from tartarus_py.core.wire import DATA_FRAME

    big = b"\x00" * (DATA_FRAME + 1)  # no MAC could be right; the size alone refuses it
    with pytest.raises(Rejected) as exc:
        codec.decode(big)
    assert exc.value.reason == "size"
    assert codec.decode(codec.encode(1, Hello(seq=1))).msg == Hello(seq=1)  # normal ones pass


def test_an_ipkt_with_absurd_hops_or_history_is_a_schema_rejection():
    """Validly signed, but no run makes 2**64 hops or a ten-million-host history: refused on
    decoding, so its next host never fails to re-encode it."""
    ok = IPkt(id=1, program=PROGRAM, payload=Payload(weights=[0.1], fitness=0.0),
              visited=[0], hops=3, born=0.0)  # fmt: skip
    cases = (
        (msgspec.structs.replace(ok, hops=2**64 - 1), {"schema"}),
        # a million-entry history is over the data frame's size before its schema is reached
        (msgspec.structs.replace(ok, visited=[0] * 1_000_001), {"size", "schema"}),
    )
    for bad, reasons in cases:
        with pytest.raises(Rejected) as exc:
            codec.decode(codec.encode(0, Migrate(ipkt=bad)))
        assert exc.value.reason in reasons
    assert codec.decode(codec.encode(0, Migrate(ipkt=ok))).msg.ipkt == ok


def test_a_signed_frame_nested_thousands_deep_is_a_schema_rejection_not_a_crash():
    # A swarm member's report whose result nests 3,000 deep: msgspec raises RecursionError,
    # which must not escape the codec (it once ended a sweep with a traceback).
    from tartarus_py.backends.zenoh.control import Channels, Report
    from tartarus_py.core.record import NodeReport

    deep: object = 0
    for _ in range(3000):
        deep = {"x": deep}
    raw = msgspec.msgpack.Encoder().encode  # the codec's encoder would recurse as well
    ch = Channels(b"k" * 32, 1)
    report = NodeReport(1, {}, 0, 0, 0, 0, {}, result={"x": 1})
    frame = ch.seal("report", Report(report=report))
    body = raw(
        [
            1,
            10**15,
            {
                "type": "report",
                "report": {**msgspec.to_builtins(report), "result": {"x": "PLACEHOLDER"}},
            },
        ]
    )
    body = body.replace(msgspec.msgpack.encode("PLACEHOLDER"), b"\x81\xa1x" * 2999 + b"\x00")
    codec = ch.codecs["report"]
    with pytest.raises(Rejected) as exc:
        codec.decode(codec.mac(body) + body)
    assert exc.value.reason == "schema" and "Recursion" in str(exc.value)
    assert codec.decode(frame).msg.report == report
