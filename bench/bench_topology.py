"""What the controller sends per topology epoch, by swarm size (issue 23's figure: bytes per
epoch at N = 1,000, before and after each node got only its own share).

    python bench/bench_topology.py                 # N = 100, 1,000 and 10,000
    python bench/bench_topology.py --nodes 1000

For each N it builds the run's own topology (core/topology.py, the default max degree) and
seals, with the run's control channels, what the controller sends for one epoch: the frames
of `backends/zenoh/topology.py` `share_frames` (one per node, its neighbours), and, as the
baseline in the same process, the one frame holding every node's adjacency that every node
received before (zenoh delivers a put to each subscriber). Prints bytes out of the router per
epoch for both, and their ratio.
"""

from __future__ import annotations

import argparse
import secrets

import numpy as np

from tartarus_py.backends.zenoh.control import CONTROLLER, Channels, Epoch
from tartarus_py.backends.zenoh.topology import share_frames
from tartarus_py.config import RunParams
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.core.topology import Topology


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, nargs="*", default=[100, 1000, 10000])
    args = ap.parse_args()
    plane = Channels(secrets.token_bytes(32), CONTROLLER)
    p = RunParams()
    print(f"{'N':>7}  {'edges':>7}  {'whole epoch to all':>20}  {'shares':>12}  ratio")
    for n in args.nodes:
        rng = np.random.default_rng(RunSeeds(0, n).topology)
        topo = Topology(
            n, rng, max_degree=p.max_degree, rewire=p.rewire, fraction=p.rewire_fraction
        )
        adj = [sorted(a) for a in topo.adj]
        edges = sum(len(a) for a in adj) // 2
        whole = len(plane.seal("topo", Epoch(epoch=1, adj=adj)))
        before = whole * n  # one frame, delivered to each of the n nodes
        after = sum(len(frame) for _, frame in share_frames(plane, 1, adj))
        print(f"{n:>7}  {edges:>7}  {before:>18,} B  {after:>10,} B  {before / after:,.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
