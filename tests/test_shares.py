"""backends/zenoh/topology.py: each node's share of a topology epoch, and what it costs."""

import secrets

from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.backends.zenoh.control import CONTROLLER, Channels, Epoch, Share
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.links import Links
from tartarus_py.backends.zenoh.topology import share_frames, shares_of

KEY = secrets.token_bytes(32)


@st.composite
def graphs(draw):
    n = draw(st.integers(1, 30))
    edges = draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=60))
    adj = [set() for _ in range(n)]
    for a, b in edges:
        if a != b:
            adj[a].add(b)
            adj[b].add(a)
    return [sorted(a) for a in adj]


@given(graphs(), st.integers(0, 10_000))
def test_every_node_learns_its_own_neighbours_and_nothing_else(adj, epoch):
    plane = Channels(KEY, CONTROLLER)
    frames = share_frames(plane, epoch, adj)
    assert [i for i, _ in frames] == list(range(len(adj)))
    for i, frame in frames:
        links = Links(None, Keys("r"), i)
        msg = Channels(KEY, i).open("topo", frame, {}, replay=False).msg
        links.add([msg])
        assert links.adj == {epoch: frozenset(adj[i])}
    # A query's answer holds the same shares, for that node only.
    answer = shares_of(0, [Epoch(epoch=epoch, adj=adj)])
    assert answer.shares == [Share(epoch=epoch, node=0, nbrs=adj[0])]


def test_what_an_epoch_costs_grows_with_its_edges_not_n_times_them():
    """The measure bench/bench_topology.py prints, checked to fail on the old fan-out: the
    whole epoch to every node costs N times what the shares cost, give or take framing."""
    plane = Channels(KEY, CONTROLLER)
    for n in (50, 400):
        adj = [sorted({(i + 1) % n, (i - 1) % n}) for i in range(n)]  # a ring
        shares = sum(len(f) for _, f in share_frames(plane, 1, adj))
        whole = len(plane.seal("topo", Epoch(epoch=1, adj=adj))) * n
        assert shares < 120 * n  # per node: its two neighbours, a MAC and framing
        assert whole > n * shares / 20
