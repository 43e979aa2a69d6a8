"""The zenoh backend's launcher: one session and one process factory for a set of runs.

`ZenohLauncher` opens its own router (by default on a unix socket in a private folder, so no
other user of the machine can reach it; or where --listen says) or joins the router given by
--connect as a client, and starts a forkserver before any session is open, with zenoh, numpy,
the node module and the caller's modules preloaded and warmed; `run(experiment)` runs one
experiment of any kind through its control plane (run.py) and returns its RunRecord. The
backend imports no experiment: it is handed the experiment object and `resolve`, the function
node processes turn the spec's experiment name back into an experiment with.

Its own router binds identities (docs/zenoh.md, "The router's rules"): every node process it
starts logs in as its own account (`<node-user>-<i>`, or `<node-user>-<first>..<last>` for a
process of `--nodes-per-process` nodes; a password derived from a master it makes up
or is given), and a deny-by-default ACL lets node i put only on its own keys. The launcher's
controller is the router itself, which the rules do not constrain. Nodes from elsewhere
(--join) log in as their own accounts too when --node-password is given; without it the ACL
would lock them out, so the router then runs without one (and says so in docs/zenoh.md).
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import secrets
import shutil
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from multiprocessing import forkserver
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.accounts import node_password, pack_account
from tartarus_py.backends.zenoh.hosts import Assign, HostPool
from tartarus_py.backends.zenoh.pack import pack_ranges
from tartarus_py.backends.zenoh.run import ZenohRun
from tartarus_py.backends.zenoh.session import (
    ZenohError,
    client_config,
    open_session,
    router_config,
    router_locators,
    swarm_key,
)
from tartarus_py.config import ZenohSettings
from tartarus_py.core.experiment import Experiment
from tartarus_py.core.record import RunRecord

__all__ = ["ZenohLauncher"]

# Node processes are forked from a forkserver that imported these: what they import again (the
# parent's __main__ script, say) costs them nothing. The launcher itself is among them: a script
# that imports it at its top would otherwise have every node process import it.
_PRELOAD = [
    "zenoh",
    "numpy",
    "msgspec",
    "networkx",
    "tartarus_py.backends.zenoh.process",
    "tartarus_py.backends.zenoh.launcher",
    # The `tartarus` console script is every node process's __mp_main__, and it imports the
    # CLI: 7 ms of CPU per node process (100 nodes: 0.3 s of launch) when not preloaded.
    "tartarus_py.cli",
]
_FREEZE = "tartarus_py.backends.zenoh.warm"  # last: warm up the control codec, gc.freeze()

# (run id, endpoint, how many) when a run waits for nodes that join from elsewhere.
Notify = Callable[[str, str, int], None]


class ZenohLauncher:
    """One zenoh session for a set of runs; `run(experiment)` runs one and returns its record."""

    def __init__(
        self,
        z: ZenohSettings,
        *,
        resolve: Callable[[str, bytes], Any],
        preload: Sequence[str] = (),
        notify: Notify | None = None,
        nodes: int = 0,
        sizes: Sequence[int] = (),
        watch: int | None = None,
    ) -> None:
        """`nodes`: the most nodes a run of this launcher has (its router's node accounts);
        `sizes`: the runs' sizes, for the accounts of packed processes (--nodes-per-process);
        `watch`: a port to serve the runs' live page on (livepage.py), with an observer
        account on its own router for `tartarus watch` from another terminal."""
        self.z = z
        self.watch = watch
        self.page: Any = None
        self.observer: tuple[str, str] | None = None
        self.nodes = nodes
        k = z.nodes_per_process
        self.packs = sorted({r for n in sizes or (nodes,) for r in pack_ranges(n, k)})
        self.private_dir = ""
        self.resolve = resolve
        self.preload = [*_PRELOAD, *preload, _FREEZE]
        self.notify = notify
        self.session: zenoh.Session | None = None
        self.endpoint = ""
        self.key = swarm_key(z)
        self.pool: HostPool | None = None
        self.pool_lock = threading.Lock()
        self.accounts = False  # its own router holds node accounts (set when it is opened)
        self._host_sub: Any = None  # host agents' offers, with --hosts

    def __enter__(self) -> ZenohLauncher:
        if "forkserver" in mp.get_all_start_methods():
            self.ctx = mp.get_context("forkserver")
            self.ctx.set_forkserver_preload(self.preload)
            forkserver.ensure_running()  # before any session exists in this process
        else:
            self.ctx = mp.get_context("spawn")
        if self.z.connect:
            self.endpoint = self.z.connect
            self.session = open_session(
                client_config(self.z, self.endpoint, user=self.z.user, password=self.z.password),
                joining=self.endpoint,
            )
        else:
            self.private_dir = tempfile.mkdtemp(prefix="tartarus-")  # mode 700
            try:
                self._open_router()
            except BaseException:
                shutil.rmtree(self.private_dir, ignore_errors=True)
                raise
        if self.z.hosts or self.watch is not None:
            try:
                if self.z.hosts:
                    self._gather_hosts()
                if self.watch is not None:
                    self._serve_page()
            except BaseException:
                self.__exit__()
                raise
        return self

    def _serve_page(self) -> None:
        """--watch: the live page from this session, and how another terminal joins it."""
        import sys

        from tartarus_py.backends.zenoh.livepage import LivePage

        self.page = LivePage(self.session, port=self.watch)
        say = lambda text: print(f"tartarus: {text}", file=sys.stderr, flush=True)  # noqa: E731
        say(f"the live page of these runs: {self.page.url}")
        if self.observer is not None:
            user, password = self.observer
            path = f"{self.private_dir}/{user}.password"
            # mode 600 in the launcher's private folder (700), as --password-file asks
            with os.fdopen(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600), "w") as fh:
                fh.write(password)
            say(
                f"from another terminal: tartarus watch --connect {self.endpoint} --user {user} "
                f"--password-file {path} --http-port 0"
            )
        else:
            say(f"from another terminal: tartarus watch --connect {self.endpoint}")

    # --- host agents (hosts.py) --------------------------------------------------------------

    def _gather_hosts(self) -> None:
        """Take the first z.hosts host agents that offer, within --launch-timeout."""
        z = self.z
        if self.key is None:
            raise ZenohError(
                "--hosts needs the swarm key (--swarm-key-file or $TARTARUS_SWARM_KEY): host "
                "agents know their controller by it"
            )
        self.pool = pool = HostPool(self.key, z.hosts, z.node_password)
        s = self.session

        def on_offer(sample: Any) -> None:
            with self.pool_lock:
                answers = pool.on_offer(
                    str(sample.key_expr), sample.payload.to_bytes(), time.monotonic()
                )
                frames = [(key, pool.seal(key, msg)) for key, msg in answers]
            for key, frame in frames:
                try:
                    s.put(key, frame)
                except zenoh.ZError:  # no router now: the agent offers again
                    pass

        self._host_sub = s.declare_subscriber("tartarus/host/*/offer", on_offer)
        print(f"tartarus: waiting for {z.hosts} host agents at {self.endpoint}", flush=True)
        deadline = time.monotonic() + z.launch_timeout
        while not pool.complete():
            if time.monotonic() > deadline:
                raise ZenohError(
                    f"only {len(pool.hosts)} of {z.hosts} host agents offered within "
                    f"{z.launch_timeout:g} s (tartarus host --connect ... --slots K, with this "
                    "controller's swarm key and node master password)"
                )
            time.sleep(0.05)
        print("tartarus: hosts " + ", ".join(pool.hosts), flush=True)

    def place(self, run: str, nodes: int) -> dict[str, list[int]]:
        """Nodes 0..nodes-1 of `run` on the hosts ({} without hosts), each host told."""
        if self.pool is None:
            return {}
        with self.pool_lock:
            try:
                placed = self.pool.place(nodes)
            except ValueError as exc:
                raise ZenohError(str(exc)) from None
            keys = {h: self.pool.agent_key(h) for h, ns in placed.items() if ns}
            frames = [
                (k, self.pool.seal(k, Assign(run, placed[h], self.z.nodes_per_process)))
                for h, k in keys.items()
            ]
        for key, frame in frames:
            self.session.put(key, frame, congestion_control=zenoh.CongestionControl.BLOCK)
        return placed

    def gone_hosts(self) -> list[str]:
        """Hosts whose agent has been silent too long (their nodes are dead)."""
        if self.pool is None:
            return []
        with self.pool_lock:
            return self.pool.gone(time.monotonic())

    def _open_router(self) -> None:
        z = self.z
        changes: dict[str, object] = {}
        if self.nodes and (z.node_password or not z.join):
            # Node accounts, each with its own password; a master made up here when the user
            # gave none (nodes from elsewhere would need it: then --node-password is theirs).
            changes["node_password"] = z.node_password or secrets.token_hex(16)
            changes["acl"] = "on"
        if changes:
            self.z = z = dataclasses.replace(z, **changes)
        self.accounts = bool(self.nodes and "acl" in changes)
        packs = self.packs if z.nodes_per_process > 1 else ()
        if self.watch is not None and self.accounts:  # an account that may only listen
            self.observer = ("observer", secrets.token_hex(16))
        observers = [self.observer] if self.observer else []
        self.session = open_session(
            router_config(z, self.nodes, self.private_dir, packs, observers)
        )
        self.endpoint = self._local_endpoint(router_locators(self.session))

    def credentials(self, node: int, last: int | None = None) -> tuple[str, str]:
        """The zenoh user and password node `node`'s process logs in with (with `last`: the
        process hosting nodes node..last)."""
        z = self.z
        if self.accounts or (z.connect and z.node_password and z.acl == "on"):
            account = pack_account(z, node, node if last is None else last)
            return account, node_password(z.node_password, account)
        user = z.node_user or z.user
        return user, z.node_password or (z.password if not z.node_user else "")

    def _local_endpoint(self, locators: list[str]) -> str:
        listen = self.z.listen
        proto = "unixsock-stream" if listen == "private" else listen.split("/", 1)[0]
        for loc in locators:
            if loc.startswith(proto + "/"):
                return loc
        if not locators:
            raise ZenohError("the zenoh router listens nowhere")
        return locators[0]

    def __exit__(self, *exc: object) -> None:
        if self.page is not None:
            self.page.close()
            self.page = None
        if self._host_sub is not None:
            try:
                self._host_sub.undeclare()
                with self.pool_lock:
                    frames = [(k, self.pool.seal(k, m)) for k, m in self.pool.release()]
                block = zenoh.CongestionControl.BLOCK
                for key, frame in frames:  # the hosts may serve another controller now
                    self.session.put(key, frame, congestion_control=block)
            except Exception:  # noqa: BLE001 - the session closes anyway
                pass
            self._host_sub = None
        if self.session is not None:
            self.session.close()
            self.session = None
        if self.private_dir:
            shutil.rmtree(self.private_dir, ignore_errors=True)
            self.private_dir = ""

    def run(
        self,
        experiment: Experiment,
        local: Callable[[int], Mapping[str, Any]] | None = None,
        record: bool = False,
    ) -> RunRecord:
        """Run `experiment`: node i started here gets `local(i)` (its body, say); with
        `record` the record holds the run's trace (record.py `run_trace`, reports.py)."""
        return ZenohRun(self, experiment, local, record).execute()
