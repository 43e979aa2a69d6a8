"""Accounting identities on real sim runs (docs/architecture.md, "Accounting"), checked against
an independent reconstruction of the topology schedule from the run's seed."""

import math

import pytest
from conftest import spec
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.backends.sim import SimBackend
from tartarus_py.core.accounting import Accounting
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.rows import MEASURED
from tartarus_py.ipm.messages import Hello

KINDS = OrGateSharing.wire.kinds


def _traced(s):
    from tartarus_py.experiments.orgate.runs import orgate_row

    backend = None
    log = []

    def trace(now, src, dsts, msg, nbytes):
        log.append((now, src, dsts, msg, nbytes, backend.nodes[src].hosted))

    backend = SimBackend(OrGateSharing(s), trace=trace)
    row = orgate_row(s, backend.run())
    assert row == {**run_one(s), **{k: row[k] for k in MEASURED}}  # the same run
    return row, log


def _schedule(s, epochs):
    """The run's topology schedule rebuilt from its seed, one adjacency per epoch."""
    ref = SimBackend(OrGateSharing(s)).topology
    graphs = [ref.adj]
    for _ in range(epochs):
        ref.advance()
        graphs.append(ref.adj)
    return graphs


runs = st.fixed_dictionaries(
    {
        "nodes": st.integers(2, 16),
        "scheme": st.sampled_from(["bcast", "ipkt"]),
        "ipkts": st.integers(1, 2),
        "run": st.integers(0, 3),
        "counting": st.sampled_from(["unicast", "radio"]),
        "until": st.sampled_from(["cap", "converged"]),
        "iterations": st.integers(1, 40),
        "rewire_every": st.sampled_from([1.0, 2.5, 5.0]),
        "rewire": st.sampled_from(["global", "per-node"]),
    }
)


@settings(max_examples=30, deadline=None)
@given(cfg=runs)
def test_identities(cfg):
    s = spec(**cfg)
    row, log = _traced(s)
    p = s.params
    graphs = _schedule(s, row["epochs"])
    broadcasts = unicasts = 0
    expected_bytes = 0
    for now, src, dsts, msg, nbytes, hosting in log:
        adj = graphs[math.floor(now / p.rewire_every)]  # the topology at send time
        if type(msg).__name__ in ("Controller", "Hello"):
            assert dsts == adj[src], "a broadcast reaches exactly the neighbours at send time"
        else:
            assert len(dsts) == 1 and dsts[0] in adj[src]
        if isinstance(msg, Hello):
            assert hosting > 0, "only nodes holding an iPkt send hellos"
        is_broadcast = type(msg).__name__ in ("Controller", "Hello")
        broadcasts += len(dsts) if is_broadcast else 0
        unicasts += 0 if is_broadcast else 1
        copies = 1 if (is_broadcast and p.counting == "radio") else len(dsts)
        expected_bytes += copies * nbytes
    fanout = sum(len(d) for _, _, d, _, _, _ in log)
    assert row["receives"] == fanout  # nothing lost, nothing half-counted at the end
    if p.counting == "unicast":
        assert row["sends"] == row["receives"]
        for kind in KINDS:
            assert row["by_kind"][kind]["sends"] == row["by_kind"][kind]["receives"]
    else:
        assert row["sends"] == len(log)
        assert row["receives"] == broadcasts + unicasts
    assert row["bytes"] == expected_bytes
    assert row["gamma"] == pytest.approx((row["sends"] + row["receives"]) / s.nodes)
    if s.scheme == "bcast":
        assert (
            row["by_kind"]["hello"]["sends"] == 0 and row["by_kind"]["ipkt-migration"]["sends"] == 0
        )
    else:
        assert row["by_kind"]["controller"]["sends"] == 0
        assert row["by_kind"]["ipkt-migration"]["sends"] == row["migrations"]


def test_energy_first_order_radio_model():
    e = Accounting.energy_j(1000, 3000, e_elec=50e-9, e_amp=100e-12, distance_m=10.0)
    assert e == pytest.approx(8000 * (50e-9 + 100e-12 * 100) + 24000 * 50e-9)
    row = run_one(spec(nodes=10, scheme="bcast", iterations=20, until="cap"))
    assert row["energy_j"] == pytest.approx(
        Accounting.energy_j(
            row["bytes"], row["bytes_received"], e_elec=50e-9, e_amp=100e-12, distance_m=10.0
        )
    )


def test_radio_counting_costs_fewer_sends_for_the_same_run():
    uni = run_one(spec(nodes=30, scheme="bcast", iterations=30, until="cap"))
    radio = run_one(spec(nodes=30, scheme="bcast", iterations=30, until="cap", counting="radio"))
    assert radio["receives"] == uni["receives"]
    assert radio["sends"] < uni["sends"]
    assert radio["curve"] == uni["curve"]  # counting changes the bill, not the run


def test_isolated_radio_broadcast_still_costs_a_send():
    acc = Accounting(2, "radio", KINDS)
    acc.transmit(0, "controller", 100, 0, True)
    assert acc.totals() == {"sends": 1, "receives": 0, "bytes_sent": 100, "bytes_received": 0}
    acc = Accounting(2, "unicast", KINDS)
    acc.transmit(0, "controller", 100, 0, True)
    assert acc.totals()["sends"] == 0
