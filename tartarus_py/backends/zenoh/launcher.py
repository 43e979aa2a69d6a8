"""The zenoh backend's launcher: one session and one process factory for a set of runs.

`ZenohLauncher` opens a router on a free loopback port (or joins the router given by
--connect as a client) and starts a forkserver before any session is open, with zenoh, numpy,
the node module and the caller's modules preloaded and warmed; `run(experiment)` runs one
experiment of any kind through its control plane (run.py) and returns its RunRecord. The
backend imports no experiment: it is handed the experiment object and `resolve`, the function
node processes turn the spec's experiment name back into an experiment with.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Mapping, Sequence
from multiprocessing import forkserver
from typing import Any

import zenoh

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
    ) -> None:
        self.z = z
        self.resolve = resolve
        self.preload = [*_PRELOAD, *preload, _FREEZE]
        self.notify = notify
        self.session: zenoh.Session | None = None
        self.endpoint = ""
        self.key = swarm_key(z)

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
            self.session = open_session(router_config(self.z))
            self.endpoint = self._local_endpoint(router_locators(self.session))
        return self

    def _local_endpoint(self, locators: list[str]) -> str:
        proto = self.z.listen.split("/", 1)[0]
        for loc in locators:
            if loc.startswith(proto + "/"):
                return loc
        if not locators:
            raise ZenohError("the zenoh router listens nowhere")
        return locators[0]

    def __exit__(self, *exc: object) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None

    def run(
        self,
        experiment: Experiment,
        local: Callable[[int], Mapping[str, Any]] | None = None,
    ) -> RunRecord:
        """Run `experiment`: node i started here gets `local(i)` (its body, say)."""
        return ZenohRun(self, experiment, local).execute()
