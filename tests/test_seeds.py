"""The run's seeding recipe (tartarus_py/core/seeds.py): its streams never change."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.core.seeds import RunSeeds


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**63 - 1), st.integers(1, 300))
def test_each_node_stream_is_the_one_spawning_all_of_them_gives(seed, nodes):
    seeds = RunSeeds(seed, nodes)
    ref = np.random.SeedSequence(seed).spawn(6)
    for got, parent in ((seeds.nodes, ref[3]), (seeds.timing, ref[4])):
        want = parent.spawn(nodes)
        assert len(got) == nodes
        for k in {0, nodes // 2, nodes - 1}:
            assert got[k].spawn_key == want[k].spawn_key
            assert (got[k].generate_state(4) == want[k].generate_state(4)).all()
        assert got[-1].spawn_key == want[-1].spawn_key
    with pytest.raises(IndexError):
        seeds.nodes[nodes]
