"""Traces (core/trace.py, results/tracefile.py): what a run's trace holds agrees with its row."""

import json
import zipfile
from collections import Counter

import numpy as np
import pytest
from conftest import spec
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.core.clock import RunClock
from tartarus_py.core.record import solved_curve
from tartarus_py.core.trace import GROUPS, RunTrace, TracePart, merge, pack, unpack
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.rows import comparable
from tartarus_py.results.tracefile import TraceError, read_trace, write_trace


def _traced(tmp_path, **kw):
    row = run_one(spec(**kw), traces=tmp_path)
    return row, read_trace(tmp_path / row["trace"].split("/", 1)[1])


def test_a_trace_agrees_with_its_row_sends_receives_hops_and_solved(tmp_path):
    row, t = _traced(tmp_path, nodes=30, scheme="ipkt", ipkts=3)
    _check_against_row(row, t, 30)
    assert row["migrations"] > 0
    assert set(np.unique(t.cols["hop_ipkt"]).tolist()) == {0, 1, 2}
    c, kinds = t.cols, t.meta["kinds"]
    # hellos are broadcasts, migrations and replies unicasts
    for k, b in zip(c["send_kind"], c["send_bcast"], strict=True):
        assert b == (kinds[k] == "hello"), kinds[k]
    for edges in t.epoch_edges:  # every epoch the run reached: degree <= max_degree
        assert np.bincount(edges.ravel(), minlength=30).max() <= 5
    assert t.meta["row"]["run_seed"] == row["run_seed"] and t.meta["nodes"] == 30
    assert t.meta["ipkts_start"] == {str(i): h for i, h in enumerate(ipkt_hosts_of(row))}


def ipkt_hosts_of(row):
    from tartarus_py.core.seeds import RunSeeds
    from tartarus_py.experiments.orgate.experiment import ipkt_hosts

    s = spec(nodes=row["nodes"], scheme=row["scheme"], ipkts=row["ipkts"])
    return ipkt_hosts(s, RunSeeds(s.run_seed, s.nodes))


def test_an_ipkt_hops_only_along_an_edge_of_the_epoch_it_left_in(tmp_path):
    _, t = _traced(tmp_path, nodes=25, scheme="ipkt", ipkts=4)
    c = t.cols
    for e, a, b in zip(c["hop_epoch"], c["hop_src"], c["hop_dst"], strict=True):
        edges = {tuple(x) for x in t.epoch_edges[e].tolist()}
        assert (min(a, b), max(a, b)) in edges


def test_the_same_seed_gives_the_same_trace_and_tracing_changes_no_result(tmp_path):
    a, ta = _traced(tmp_path / "a", nodes=20, scheme="bcast")
    b, tb = _traced(tmp_path / "b", nodes=20, scheme="bcast")
    for name in ta.cols:
        assert np.array_equal(ta.cols[name], tb.cols[name]), name
    plain = run_one(spec(nodes=20, scheme="bcast"))
    assert comparable(a) == comparable(b) == comparable(plain)
    assert a["trace"] == "a/20-bcast-0-0.npz" and plain["trace"] is None  # parent/name
    assert ta.cols["send_bcast"].all()  # a b-cast run sends broadcasts only


def test_a_trace_of_another_version_or_a_damaged_one_is_refused_in_one_line(tmp_path):
    part = TracePart(send_t=[1.0], send_src=[0], send_kind=[0], send_fanout=[1], send_bcast=[1])
    meta = {"nodes": 2, "kinds": ["controller"]}
    good = write_trace(tmp_path / "t.npz", RunTrace(part, [(0.0, [(1,), (0,)])]), meta)
    assert read_trace(good).epoch_edges[0].tolist() == [[0, 1]]
    with np.load(good) as z:
        arrays = dict(z)
    meta = json.loads(arrays["meta"].tobytes())
    meta["version"] = 99
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "v99.npz", **arrays)
    with pytest.raises(TraceError, match="format version 99.*reads version 1"):
        read_trace(tmp_path / "v99.npz")
    arrays["meta"] = np.frombuffer(json.dumps({**meta, "version": 1}).encode(), dtype=np.uint8)
    arrays["send_src"] = np.zeros(3, dtype=np.int32)  # its columns no longer agree
    np.savez(tmp_path / "torn.npz", **arrays)
    with pytest.raises(TraceError, match="damaged.*send columns"):
        read_trace(tmp_path / "torn.npz")
    for column, value in (("send_src", 2), ("send_kind", 1), ("send_t", np.nan)):
        bad = dict(arrays)
        bad["meta"] = arrays["meta"]
        bad["send_src"] = np.zeros(1, dtype=np.int32)
        bad[column] = np.asarray([value], dtype=arrays[column].dtype)
        np.savez(tmp_path / "range.npz", **bad)
        with pytest.raises(TraceError, match=f"its {column} column holds a value out of range"):
            read_trace(tmp_path / "range.npz")
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not a zip")
    for bad in ("junk.npz", "missing.npz"):
        with pytest.raises(TraceError) as info:
            read_trace(tmp_path / bad)
        assert "\n" not in str(info.value)


def test_a_trace_that_would_inflate_or_allocate_without_bound_is_refused(tmp_path, monkeypatch):
    """A 1 MB .npz inflated to 1.09 GB, and `meta.nodes = 2e8` sized arrays by it."""
    from tartarus_py.results import tracefile

    part = TracePart(send_t=[1.0], send_src=[0], send_kind=[0], send_fanout=[1], send_bcast=[1])
    good = write_trace(tmp_path / "t.npz", RunTrace(part, [(0.0, [(1,), (0,)])]), {"nodes": 2})
    with np.load(good) as z:
        arrays = dict(z)
    meta = json.loads(arrays["meta"].tobytes())
    arrays["meta"] = np.frombuffer(json.dumps({**meta, "nodes": 2 * 10**8}).encode(), np.uint8)
    np.savez(tmp_path / "nodes.npz", **arrays)
    with pytest.raises(TraceError, match="names 200000000 nodes"):
        read_trace(tmp_path / "nodes.npz")
    # An .npy header that claims a billion floats in a member of a few bytes.
    with zipfile.ZipFile(tmp_path / "claims.npz", "w") as zf, zf.open("send_t.npy", "w") as fh:
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "<f8", "fortran_order": False, "shape": (10**9,)}
        )
    with pytest.raises(TraceError, match="claims more than it holds"):
        read_trace(tmp_path / "claims.npz")
    monkeypatch.setattr(tracefile, "TRACE_MAX", 64)  # the bound, not a 256 MiB file here
    with pytest.raises(TraceError, match="would inflate to more than"):
        read_trace(good)


_ids = st.lists(st.integers(0, 1000), max_size=20)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_a_packed_part_round_trips_and_a_corrupt_one_is_a_value_error(data):
    cols = {}
    for names in GROUPS.values():
        n = data.draw(st.integers(0, 6))
        for c in names:
            floats = c.endswith("_t") or c[-2:] in ("_x", "_y") or c == "pose_th"
            elem = st.floats(-1e3, 1e3, allow_nan=False) if floats else st.integers(-1, 1000)
            cols[c] = data.draw(st.lists(elem, min_size=n, max_size=n))
    part = TracePart(**cols)
    blob = pack(part)
    assert unpack(blob) == part
    cut = data.draw(st.integers(0, len(blob) - 1))
    flipped = bytearray(blob)
    flipped[cut] ^= 0xFF
    for bad in (blob[:cut], bytes(flipped)):
        try:
            got = unpack(bad)
        except ValueError:
            continue
        assert isinstance(got, TracePart)  # a flip that still inflates to a valid part


def test_a_part_whose_columns_disagree_is_refused():
    import msgspec

    forged = msgspec.msgpack.encode({"send_t": [1.0, 2.0], "send_src": [0]})
    import zlib

    with pytest.raises(ValueError, match="send columns differ"):
        unpack(zlib.compress(forged))
    with pytest.raises(ValueError, match="larger than 64 MiB"):
        unpack(zlib.compress(b"\0" * (65 << 20)))


def test_merge_keeps_every_event_in_time_order():
    a = TracePart(hop_t=[3.0, 1.0], hop_ipkt=[0, 0], hop_src=[1, 2], hop_dst=[2, 1],
                  hop_epoch=[0, 0])  # fmt: skip
    b = TracePart(hop_t=[2.0], hop_ipkt=[1], hop_src=[5], hop_dst=[6], hop_epoch=[0])
    m = merge([a, b])
    assert m.hop_t == [1.0, 2.0, 3.0] and m.hop_ipkt == [0, 1, 0] and m.hop_src == [2, 5, 1]


# --- on zenoh: every node records its own events and sends them in its report ----------------


def _check_against_row(row, t, n):
    c, kinds = t.cols, t.meta["kinds"]
    sends, receives = Counter(), Counter()
    for k, fan in zip(c["send_kind"], c["send_fanout"], strict=True):
        sends[kinds[k]] += int(fan)
    for k in c["recv_kind"]:
        receives[kinds[k]] += 1
    for kind, counts in row["by_kind"].items():
        assert (sends[kind], receives[kind]) == (counts["sends"], counts["receives"]), kind
    assert len(c["hop_t"]) == row["migrations"]
    events = list(zip(c["solved_t"].tolist(), c["solved_node"].tolist(),
                      c["solved_state"].astype(bool).tolist(), strict=True))  # fmt: skip
    assert [k for _, k in solved_curve(events, n)] == [k for _, k in row["curve"]]
    assert len(t.epoch_t) == row["epochs"] + 1 and t.meta["lost"] == []


@pytest.mark.slow
def test_a_zenoh_run_is_traced_by_its_nodes_and_agrees_with_its_row(tmp_path, marker):
    from conftest import cli

    _, env = marker
    out = tmp_path / "z"
    args = ["--nodes", "8", "--runs", "1", "--schemes", "ipkt", "--ipkts", "3", "--until", "cap",
            "--iterations", "20", "--period", "0.05", "--trace"]  # fmt: skip
    proc = cli("emulate", "--backend", "zenoh", "--quiet", "--out", str(out), *args, env=env)
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    row = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    t = read_trace(out / row["trace"])
    assert t.meta["backend"] == "zenoh" and row["migrations"] > 0
    _check_against_row(row, t, 8)
    assert set(np.unique(t.cols["send_src"]).tolist()) == set(range(8))


def test_a_forged_or_missing_part_is_counted_and_its_node_listed_as_lost():
    from collections import Counter as C

    from tartarus_py.backends.zenoh.control import Epoch
    from tartarus_py.backends.zenoh.record import run_trace
    from tartarus_py.core.record import NodeReport

    def report(i, trace):
        return NodeReport(node=i, by_kind={}, evaluations=0, migrations=0, hello_rounds=0,
                          undeliverable=0, rejected={}, trace=trace)  # fmt: skip

    def sends(src, kind=0):
        return TracePart(send_t=[1.0], send_src=[src], send_kind=[kind], send_fanout=[1],
                         send_bcast=[1])  # fmt: skip

    solved = TracePart(solved_t=[1.0], solved_node=[4], solved_state=[1])
    reports = {
        0: report(0, pack(sends(0))),
        1: report(1, pack(sends(2))),  # another node's events
        2: report(2, b"\x78garbage"),
        4: report(4, pack(solved)),  # solved events are the controller's
        5: report(5, pack(sends(5, kind=3))),  # a kind the wire does not have
    }
    rejected = C()
    epochs = {e: Epoch(epoch=e, adj=[[1], [0], [], [], [], []]) for e in range(3)}
    solved = [(0.5, 1, True), (0.7, 1, True)]
    clock = RunClock(5.0, 40, 0.1)
    t = run_trace(6, ("controller",), reports, epochs, solved, clock, 7.0, rejected)
    assert t.lost == [1, 2, 3, 4, 5] and rejected["trace-part"] == 4
    assert t.part.send_src == [0]  # node 0's own part is kept
    assert t.part.solved_node == [1] and t.part.solved_t == [0.5]  # changes only
    assert [s for s, _ in t.epochs] == [0.0, 5.0]  # the epochs the run reached (t = 7)


@pytest.mark.slow
def test_zenoh_robots_send_their_steps_in_their_reports(tmp_path, marker):
    from conftest import cli

    _, env = marker
    out = tmp_path / "l"
    proc = cli("learn", "--backend", "zenoh", "--scenario", "s2", "--robots", "2", "--iterations",
               "6", "--test-steps", "20", "--runs", "1", "--trace", "--quiet", "--out", str(out),
               env=env)  # fmt: skip
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    row = json.loads((out / "runs.jsonl").read_text().splitlines()[0])
    t = read_trace(out / row["trace"])
    steps = {d["robot"]: d["steps"] for d in row["robots_detail"]}
    assert np.bincount(t.cols["pose_node"]).tolist() == [steps[0], steps[1]]
    assert t.meta["backend"] == "zenoh" and t.meta["lost"] == []
