"""The sim backend (tartarus_py/backends/sim.py) driving real swarms."""

from conftest import spec

from tartarus_py.backends.sim import SimBackend
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.rows import comparable
from tartarus_py.ipm.messages import Hello


def _strip(row):
    return comparable(row)


def test_same_seed_same_results_different_seed_different_results():
    for scheme in ("bcast", "ipkt"):
        a = run_one(spec(nodes=30, scheme=scheme, ipkts=3))
        b = run_one(spec(nodes=30, scheme=scheme, ipkts=3))
        c = run_one(spec(nodes=30, scheme=scheme, ipkts=3, seed=1))
        assert _strip(a) == _strip(b)
        assert a["curve"] != c["curve"]


def test_until_cap_runs_every_node_to_the_cap():
    row = run_one(spec(nodes=12, scheme="ipkt", iterations=25, until="cap"))
    assert row["evaluations"] == 12 * 25
    assert 25 < row["end_time"] < 25 * 1.1 + 1


def test_until_converged_stops_at_t90():
    row = run_one(spec(nodes=20, scheme="bcast"))
    assert not row["censored"] and row["end_time"] == row["t90"]
    assert row["solved_final"] >= 18
    assert row["eta"] == round(row["t90"] - row["t_first"], 6)


def test_a_short_cap_is_censored_not_a_number():
    row = run_one(spec(nodes=20, scheme="ipkt", iterations=3))
    assert row["censored"] and row["eta"] is None and row["t90"] is None


def test_forged_and_corrupt_frames_are_counted_and_the_run_goes_on():
    s = spec(nodes=10, scheme="ipkt", iterations=30, until="cap")
    backend = SimBackend(OrGateSharing(s))
    good = backend.codec.encode(1, Hello(seq=1))
    forged = OrGateSharing.wire.codec(b"x" * 32).encode(1, Hello(seq=1))
    backend.deliver(1, (0,), forged, 3.0)
    backend.deliver(1, (0, 2), good[:-3], 4.0)  # truncated
    backend.deliver(1, (0,), good[:40] + bytes([good[40] ^ 0xFF]) + good[41:], 5.0)  # corrupt
    backend.deliver(2, (0,), good, 6.0)  # signed by the swarm but claiming another sender
    record = backend.run()
    assert record.rejected == {"mac": 4, "source": 1}
    assert sum(n.learner.evaluations for n in backend.nodes) == 10 * 30


def test_messages_arrive_after_the_latency():
    s = spec(nodes=2, scheme="bcast", iterations=5, until="cap")
    backend = SimBackend(OrGateSharing(s))
    seen = []
    node = backend.nodes[0]
    original = node.on_message

    def on_message(now, src, msg):
        seen.append(now)
        return original(now, src, msg)

    node.on_message = on_message
    backend.deliver(1, (0,), backend.codec.encode(1, Hello(seq=1)), 0.25)
    backend.run()
    assert seen[0] == 0.25
