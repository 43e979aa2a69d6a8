"""The dynamic network: random graphs with degrees 0..max, re-drawn over time.

Functions of `(n, rng, ...)` returning networkx graphs, and a `Topology` schedule that holds the
current epoch's graph with sorted neighbour tuples for the backends (docs/interpretations.md,
"Rewiring").
"""

from __future__ import annotations

import networkx as nx
import numpy as np

__all__ = ["Topology", "random_graph", "rewire_nodes"]


def random_graph(n: int, rng: np.random.Generator, max_degree: int = 5) -> nx.Graph:
    """A fresh random graph: each node draws a degree target uniform on 0..max_degree, stubs are
    paired at random, and self-loops and repeated pairs are dropped, so degree <= target."""
    targets = rng.integers(0, max_degree + 1, size=n)
    stubs = np.repeat(np.arange(n), targets)
    rng.shuffle(stubs)
    pairs = stubs[: len(stubs) // 2 * 2].reshape(-1, 2)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from(pairs.tolist())
    return g


def rewire_nodes(
    g: nx.Graph, rng: np.random.Generator, max_degree: int = 5, fraction: float = 0.2
) -> nx.Graph:
    """Per-node random rewiring: each node, with probability `fraction`, drops its links and
    links to a new degree target of random partners that still have room (degree < max)."""
    h = g.copy()
    n = h.number_of_nodes()
    chosen = np.flatnonzero(rng.random(n) < fraction)
    for v in chosen.tolist():
        h.remove_edges_from(list(h.edges(v)))
    degree = np.array([d for _, d in sorted(h.degree())], dtype=np.int64)
    for v in chosen.tolist():
        want = int(rng.integers(0, max_degree + 1)) - int(degree[v])
        if want <= 0:
            continue
        room = degree < max_degree
        room[v] = False
        room[list(h.adj[v])] = False
        free = np.flatnonzero(room)
        if len(free) == 0:
            continue
        partners = rng.choice(free, size=min(want, len(free)), replace=False)
        for u in partners.tolist():
            h.add_edge(v, u)
            degree[u] += 1
            degree[v] += 1
    return h


class Topology:
    """The epoch schedule of one run: `advance()` draws the next graph from the run's generator."""

    def __init__(
        self,
        n: int,
        rng: np.random.Generator,
        *,
        max_degree: int = 5,
        rewire: str = "global",
        fraction: float = 0.2,
    ) -> None:
        if rewire not in ("global", "per-node"):
            raise ValueError(f"unknown rewiring {rewire!r}")
        self.n, self.rng, self.max_degree = n, rng, max_degree
        self.rewire, self.fraction = rewire, fraction
        self.epoch = 0
        self._set(random_graph(n, rng, max_degree))

    def _set(self, g: nx.Graph) -> None:
        self.graph = g
        self.adj: list[tuple[int, ...]] = [tuple(sorted(g.adj[v])) for v in range(self.n)]
        self.adj_sets: list[frozenset[int]] = [frozenset(a) for a in self.adj]
        # (epoch, neighbours, as a set) per node: what the interpreter asks at every send.
        self.links = [(self.epoch, a, s) for a, s in zip(self.adj, self.adj_sets, strict=True)]

    def advance(self) -> None:
        self.epoch += 1
        if self.rewire == "global":
            self._set(random_graph(self.n, self.rng, self.max_degree))
        else:
            self._set(rewire_nodes(self.graph, self.rng, self.max_degree, self.fraction))

    def neighbours(self, v: int) -> tuple[int, ...]:
        return self.adj[v]
