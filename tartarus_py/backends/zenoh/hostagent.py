"""`tartarus host`: a machine's agent that starts the node processes a controller assigns to it
(hosts.py has the protocol; docs/zenoh.md, "Swarms across hosts").

The agent starts its forkserver before any session (zenoh and numpy preloaded, as the
launcher's), joins its machine's router at --connect, and offers its slots until a controller
takes it. For each run it is assigned, it starts those nodes, each connected to the same
router, and reaps them as they end with their run. On SIGTERM or Ctrl-C it ends its nodes by
PID (joined, then terminated, then killed) and closes its session. If the agent itself is
killed, its forkserver exits and every node it started gets SIGTERM from the kernel
(process.py: a launched node asks for its parent's death signal).
"""

from __future__ import annotations

import multiprocessing as mp
import queue
import secrets
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from multiprocessing import forkserver
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.accounts import node_account, node_password
from tartarus_py.backends.zenoh.control import PROTOCOL
from tartarus_py.backends.zenoh.hosts import (
    HOST_GRACE_S,
    OFFER_S,
    Assign,
    Offer,
    Refuse,
    Release,
    Signer,
    Taken,
    offer_key,
    to_agent_key,
)
from tartarus_py.backends.zenoh.process import NodeArgs, end_processes, without_secrets
from tartarus_py.backends.zenoh.process import main as node_main
from tartarus_py.backends.zenoh.session import client_config, direct, open_session
from tartarus_py.config import ZenohSettings

__all__ = ["HostAgent"]

# As the launcher's (launcher.py): the CLI too, since `tartarus` is each node's __mp_main__.
_PRELOAD = ["numpy", "zenoh", "tartarus_py.backends.zenoh.process", "tartarus_py.cli"]
_END_S = 5.0


class HostAgent:
    """Host `name` with `slots` slots at the router z.connect, for controllers that hold `key`."""

    def __init__(
        self,
        z: ZenohSettings,
        name: str,
        slots: int,
        key: bytes,
        resolve: Callable[[str, bytes], Any],
        preload: Sequence[str] = (),
    ) -> None:
        self.z, self.name, self.slots, self.key, self.resolve = z, name, slots, key, resolve
        self.preload = [*_PRELOAD, *preload, "tartarus_py.backends.zenoh.warm"]
        self.agent = secrets.token_hex(6)
        self.signer = Signer(key, self.agent, name, z.node_password)
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.procs: dict[tuple[str, int], Any] = {}
        self.taken_by = ""
        self.heard_at = 0.0  # the last frame from the controller that took this host
        self.rejected: Counter[str] = Counter()
        self.stop = threading.Event()

    def serve(self) -> int:
        """Offer, start what is assigned, until stopped: 0, or 2 when refused."""
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(self.preload)
        forkserver.ensure_running()  # before the session: never fork after one is open
        self.ctx = ctx
        signal.signal(signal.SIGTERM, lambda *_: self.stop.set())
        z = self.z
        conf = client_config(z, z.connect, user=z.user, password=z.password, reconnect=True)
        with open_session(conf, joining=z.connect) as s:
            sub = s.declare_subscriber(
                to_agent_key(self.name, self.agent),
                direct(lambda x: self.inbox.put(x.payload.to_bytes())),
            )
            print(
                f"tartarus host: {self.name} offers {self.slots} slots at {z.connect}", flush=True
            )
            try:
                return self._loop(s)
            except KeyboardInterrupt:
                return 0
            finally:
                end_processes(list(self.procs.values()), _END_S)
                sub.undeclare()
                if self.rejected:  # what was refused, so a forgery is seen, not silent
                    counts = ", ".join(f"{k} {v}" for k, v in sorted(self.rejected.items()))
                    print(f"tartarus host: {self.name} refused frames: {counts}", flush=True)

    def _loop(self, s: Any) -> int:
        offered = 0.0
        while not self.stop.is_set():
            at = time.monotonic()
            if at - offered >= OFFER_S:
                offered = at
                offer = Offer(
                    name=self.name, slots=self.slots, taken_by=self.taken_by, protocol=PROTOCOL
                )
                try:
                    s.put(offer_key(self.name), self.signer.seal(offer))
                except zenoh.ZError:  # no router now: offered again soon
                    pass
            try:
                frame = self.inbox.get(timeout=0.1)
            except queue.Empty:
                frame = None
            if frame is not None:
                f = self.signer.open(frame, self.rejected)
                code = None
                if f is not None:
                    try:
                        code = self._handle(f.src, f.msg, s)
                    except Exception:  # noqa: BLE001 - a signed frame no check refused
                        self.rejected["error"] += 1
                if code is not None:
                    return code
            for k, proc in list(self.procs.items()):
                if proc.exitcode is not None:
                    proc.join()
                    del self.procs[k]
            if self.taken_by and not self.procs and at - self.heard_at > 2 * HOST_GRACE_S:
                self._free("its controller is silent")
        return 0

    def _free(self, why: str) -> None:
        print(f"tartarus host: {self.name} is free again ({why})", flush=True)
        self.taken_by = ""

    def _handle(self, src: str, msg: Any, s: Any) -> int | None:
        if isinstance(msg, Refuse) and not self.taken_by:
            print(f"tartarus host: refused: {msg.why}", file=sys.stderr, flush=True)
            return 2
        if isinstance(msg, Taken) and not self.taken_by:
            self.taken_by = msg.controller
            print(f"tartarus host: {self.name} taken by {msg.controller}", flush=True)
        if src != self.taken_by:
            return None
        self.heard_at = time.monotonic()
        if isinstance(msg, Release):
            self._free("released")
        elif isinstance(msg, Assign):
            if len(msg.nodes) > self.slots:
                self.rejected["host-too-many"] += 1
                return None
            k = msg.per_process
            for a in range(0, len(msg.nodes), k):
                self._start(msg.run, msg.nodes[a : a + k])
            print(
                f"tartarus host: {self.name} started {len(msg.nodes)} nodes of run {msg.run}",
                flush=True,
            )
        return None

    def _start(self, run: str, nodes: list[int]) -> None:
        """One process for `nodes` (packed when more than one: pack.py). Behind this host's
        chained router, which holds node accounts but no rules (docs/zenoh.md), a packed
        process logs in as its first node."""
        z, node = self.z, nodes[0]
        user, password = z.node_user or z.user, z.password
        if z.node_password:
            user = node_account(z, node)
            password = node_password(z.node_password, user)
        node_z = without_secrets(z)
        pack = tuple(nodes) if len(nodes) > 1 else ()
        args = NodeArgs(
            z.connect, run, node, self.key, self.resolve, node_z, user, password, pack=pack
        )
        proc = self.ctx.Process(target=node_main, args=(args,), daemon=True, name=f"node-{node}")
        proc.start()
        self.procs[(run, node)] = proc
