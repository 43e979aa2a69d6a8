"""Several nodes in one OS process (`--nodes-per-process K`, docs/scaling.md, "Packed node
processes"): one zenoh session and one loop for K node drivers.

Each node keeps everything that makes it a node: its id, inbox, keys, replay windows,
accounting and node logic (a `NodeDriver` each). What they share is the process: one session
(logged in as the pack's account, which the router lets put only on the keys of the ids it
hosts: accounts.py), one interpreter and one loop that takes each node's pass in turn and
sleeps until the earliest deadline of any or a control frame for any. A node whose own logic
fails leaves the run (lives.py) and the others carry on.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from typing import TYPE_CHECKING

from tartarus_py.backends.zenoh.inbox import wait_any
from tartarus_py.backends.zenoh.node import NodeDriver
from tartarus_py.backends.zenoh.session import ZenohError, client_config, open_session

if TYPE_CHECKING:
    from tartarus_py.backends.zenoh.process import NodeArgs

__all__ = ["PackDriver", "pack_ranges"]


def pack_ranges(nodes: int, per_process: int) -> list[tuple[int, int]]:
    """The ids each process hosts, [first, last] inclusive: nodes 0..nodes-1 in blocks of
    `per_process`, the last block holding the rest."""
    k = max(1, per_process)
    return [(a, min(a + k, nodes) - 1) for a in range(0, nodes, k)]


class PackDriver:
    """Nodes `args.pack` of run `args.run`, driven in this process over one session."""

    def __init__(self, args: NodeArgs) -> None:
        self.args = args
        self.wake = threading.Event()  # set by any of the nodes' inboxes for a control frame
        self.drivers: list[NodeDriver] = []
        self.failed = 0

    def run(self) -> int:
        """Run the nodes to their end; 2 when one of them left with an error (said above)."""
        a = self.args
        conf = client_config(a.zenoh, a.endpoint, user=a.user, password=a.password, reconnect=True)
        session = open_session(conf, joining=a.endpoint)
        share = len(a.pack)
        for i in a.pack:
            one = dataclasses.replace(a, node=i, pack=(), local=a.pack_local.get(i, {}))
            self.drivers.append(NodeDriver(one, session=session, share=share, wake=self.wake))
        try:
            for d in self.drivers:
                d._setup()  # noqa: SLF001 - a packed node is set up as a lone one is
            self._loop()
        finally:
            for d in self.drivers:
                d.close()
            try:
                session.close()
            except Exception:  # noqa: BLE001 - the process ends anyway
                pass
        return 2 if self.failed else 0

    def _loop(self) -> None:
        # A node's pass is taken when its own deadline (next iteration or timer, at most
        # 0.2 s away) is due, when its last pass found frames, or when a control or answered
        # frame waits for it: its data frames wait in its channel till then, as a lone node's
        # do. Stepping every node on every wake would cost K passes per node-iteration.
        live = {d.me: d for d in self.drivers}
        wake_at = dict.fromkeys(live, 0.0)
        while live:
            now = time.monotonic()
            for me, d in list(live.items()):
                box = d.inbox
                if wake_at[me] > now and not (box.cq or box.pq):
                    continue
                try:
                    busy = d.step()
                except ZenohError as exc:  # its own logic failed: it has left (lives.leave)
                    print(f"tartarus node {me}: error: {exc}", file=sys.stderr, flush=True)
                    self.failed += 1
                    d.close()
                if d.stopped:
                    del live[me]
                    continue
                wake_at[me] = now if busy else time.monotonic() + d._wait()  # noqa: SLF001
            if live:
                seconds = min(wake_at[me] for me in live) - time.monotonic()
                wait_any([d.inbox for d in live.values()], self.wake, seconds)
