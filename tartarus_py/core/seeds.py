"""The one seeding recipe of every run (docs/architecture.md, "Seeds").

A run is fixed by one integer, its *derived seed*: `run_seed(seed, nodes, run)`, drawn from
`SeedSequence([seed, nodes, run])`, so every run of one size and index shares it whatever the
sharing scheme or controller (paired comparisons). `RunSeeds` spawns from it the run's
independent streams, always in this order:

    topology   the rewiring schedule
    placement  where iPkts start
    key        the sim backend's swarm key
    nodes      one stream per node: its learner and whatever else it draws
    timing     one stream per node: start phase and iteration jitter
    run        what the experiment draws once per run (e.g. S3's random light schedule)

Any process rebuilds the same streams from the derived seed alone: a zenoh node process
builds its own node from them, on any machine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["RunSeeds", "run_seed"]


def run_seed(seed: int, nodes: int, run: int) -> int:
    """The derived seed of run `run` of a swarm of `nodes` nodes in the sweep seeded `seed`."""
    return int(np.random.SeedSequence([seed, nodes, run]).generate_state(2, np.uint64)[0] >> 1)


class _Children(Sequence):
    """The first `n` children of `parent`, each built when asked for: child k is exactly what
    `parent.spawn(n)[k]` would be (spawn key `(*parent.spawn_key, k)`). A node process needs
    only its own, and spawning all of a 100-node run's took 2 ms of its start-up."""

    def __init__(self, parent: np.random.SeedSequence, n: int) -> None:
        self.parent, self.n = parent, n

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, k: Any) -> Any:
        if isinstance(k, slice):
            return [self[j] for j in range(*k.indices(self.n))]
        if not -self.n <= k < self.n:
            raise IndexError(k)
        p = self.parent
        return np.random.SeedSequence(
            p.entropy, spawn_key=(*p.spawn_key, k % self.n), pool_size=p.pool_size
        )


class RunSeeds:
    """The streams of one run (module docstring), as numpy SeedSequences."""

    def __init__(self, run_seed: int, nodes: int) -> None:
        self.run_seed, self.n = run_seed, nodes
        topology, placement, key, per_node, timing, run = np.random.SeedSequence(run_seed).spawn(6)
        self.topology, self.placement, self.key, self.run = topology, placement, key, run
        self.nodes: Sequence[np.random.SeedSequence] = _Children(per_node, nodes)
        self.timing: Sequence[np.random.SeedSequence] = _Children(timing, nodes)

    def swarm_key(self) -> bytes:
        """The sim backend's 32-byte swarm key (zenoh runs use their own)."""
        return bytes(self.key.generate_state(8, np.uint32).view(np.uint8))

    def node_streams(self, node: int, count: int) -> list[np.random.SeedSequence]:
        """`count` independent children of node `node`'s stream, the same on every call (a
        SeedSequence's own `spawn` gives new children each time it is called)."""
        ss = self.nodes[node]
        return [
            np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, j), pool_size=ss.pool_size)
            for j in range(count)
        ]
