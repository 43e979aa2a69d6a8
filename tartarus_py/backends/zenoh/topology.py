"""A run's topology on the wire: each node gets its own share of each epoch (docs/zenoh.md,
"What happens in a run").

A node needs only its own neighbours: it sends along its edges and judges a frame by whether
its sender was its neighbour in the epoch it was sent in (links.py). So the controller puts
each node's `Share` on that node's key (`tartarus/<run>/topo/<id>`, which only it may hear
under node accounts), and answers a node's query with its shares of recent epochs: what the
controller sends per epoch grows with the edges, where the whole epoch to every node grew
with N times the edges (bench/bench_topology.py).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from tartarus_py.backends.zenoh.control import Epoch, Share, Shares

__all__ = ["share_frames", "shares_of"]


def share_frames(
    plane: object, epoch: int, adj: Sequence[Sequence[int]]
) -> list[tuple[int, bytes]]:
    """(node, its signed share) of topology epoch `epoch` for every node of `adj`."""
    seal = plane.seal  # type: ignore[attr-defined]
    return [
        (i, seal("topo", Share(epoch=epoch, node=i, nbrs=list(nbrs)))) for i, nbrs in enumerate(adj)
    ]


def shares_of(node: int, epochs: Iterable[Epoch]) -> Shares:
    """Node `node`'s shares of `epochs` (a topology query's answer)."""
    return Shares(shares=[Share(epoch=e.epoch, node=node, nbrs=list(e.adj[node])) for e in epochs])
