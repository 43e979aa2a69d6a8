import itertools

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tartarus_py.core.topology import Topology, random_graph, rewire_nodes

sizes = st.integers(1, 200)
degrees = st.integers(0, 8)
seeds = st.integers(0, 2**32 - 1)


def _check(g: nx.Graph, n: int, max_degree: int) -> None:
    assert sorted(g.nodes) == list(range(n))
    assert nx.number_of_selfloops(g) == 0
    assert max((d for _, d in g.degree()), default=0) <= max_degree


@given(n=sizes, max_degree=degrees, seed=seeds)
def test_random_graph_invariants(n, max_degree, seed):
    _check(random_graph(n, np.random.default_rng(seed), max_degree), n, max_degree)


@given(n=sizes, max_degree=degrees, seed=seeds, fraction=st.floats(0, 1))
def test_per_node_rewiring_invariants(n, max_degree, seed, fraction):
    rng = np.random.default_rng(seed)
    g = random_graph(n, rng, max_degree)
    _check(rewire_nodes(g, rng, max_degree, fraction), n, max_degree)


@settings(max_examples=25)
@given(n=sizes, seed=seeds, rewire=st.sampled_from(["global", "per-node"]))
def test_schedule_is_symmetric_and_seeded(n, seed, rewire):
    a = Topology(n, np.random.default_rng(seed), rewire=rewire)
    b = Topology(n, np.random.default_rng(seed), rewire=rewire)
    for _ in range(4):
        assert a.adj == b.adj
        for v in range(n):
            assert v not in a.adj[v]
            assert all(v in a.adj[u] for u in a.adj[v])  # symmetric
            assert a.adj_sets[v] == set(a.adj[v]) and len(a.adj[v]) <= 5
        a.advance()
        b.advance()
    assert a.epoch == 4


def test_degrees_span_zero_to_max_and_graphs_change():
    rng = np.random.default_rng(1)
    t = Topology(200, rng)
    seen = set()
    edges = []
    for _ in range(10):
        seen |= {len(a) for a in t.adj}
        edges.append(set(t.graph.edges))
        t.advance()
    assert seen == {0, 1, 2, 3, 4, 5}  # isolated nodes happen, and degree 5 is reached
    # neighbours change over time
    assert all(e1 != e2 for e1, e2 in itertools.pairwise(edges))
    mean = np.mean([len(a) for a in t.adj])
    assert 1.8 < mean < 2.6  # targets average 2.5; dropped loops and repeats take a little


def test_per_node_rewiring_moves_only_some_nodes():
    rng = np.random.default_rng(2)
    g = random_graph(300, rng)
    h = rewire_nodes(g, rng, 5, 0.1)
    unchanged = sum(set(g.adj[v]) == set(h.adj[v]) for v in range(300))
    assert 100 < unchanged < 300
