"""A node as an OS process: what it is given, and its entry point (docs/zenoh.md).

The launcher starts `main(NodeArgs(...))` in a forkserver child for every node it owns;
`tartarus node` calls it for a node that joins from elsewhere. The node itself is
`NodeDriver` (node.py).
"""

from __future__ import annotations

import ctypes
import dataclasses
import multiprocessing.forkserver
import os
import signal
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import zenoh

from tartarus_py.backends.reaper import end
from tartarus_py.backends.zenoh.node import NodeDriver
from tartarus_py.backends.zenoh.pack import PackDriver
from tartarus_py.backends.zenoh.session import ZenohError
from tartarus_py.config import ZenohSettings
from tartarus_py.core.errors import one_line

__all__ = ["NodeArgs", "check_rebuilds", "end_processes", "main", "without_secrets"]

# A node sends a few messages per iteration: one pool of two zenoh worker threads is plenty,
# where zenoh's default of several pools costs ~17 threads (and their malloc arenas) per
# process. Read when the first session opens; an explicit setting wins.
_NODE_RUNTIME = (
    "(app: (worker_threads: 2), acc: (handover: app), tx: (handover: app), "
    "rx: (handover: app), net: (handover: app))"
)
NODE_NICENESS = 5  # launched node processes yield to their launcher
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass(frozen=True)
class NodeArgs:
    """What a node process needs: where the router is, which run and id (run '' and node -1:
    ask the controller), the swarm key, how to resolve the spec's experiment, and `local`:
    what only this process knows (a robot's body). `out`: a folder for its own event log.
    `pack`: the ids a packed process hosts (pack.py), node i given `pack_local[i]`."""

    endpoint: str
    run: str
    node: int
    key: bytes
    resolve: Callable[[str, bytes], Any]
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)
    user: str = ""
    password: str = ""
    local: Mapping[str, Any] = field(default_factory=dict)
    launched: bool = True
    out: str = ""
    spec_timeout: float = 10.0
    pack: tuple[int, ...] = ()
    pack_local: Mapping[int, Mapping[str, Any]] = field(default_factory=dict)


def without_secrets(z: ZenohSettings) -> ZenohSettings:
    """The settings a launched node process is given: its own password travels in NodeArgs,
    no other (not the controller's, not the node master password)."""
    return dataclasses.replace(
        z, password="", password_file="", node_password="", node_password_file=""
    )


def _end_with_parent() -> None:
    """SIGTERM from the kernel when the process that started this one (the forkserver of a
    launcher or host agent) ends: a killed launcher or host agent leaves no node behind.

    A forkserver ends when every holder of its "alive" pipe has, and each process it forks
    is handed a copy (multiprocessing/forkserver.py), so that it can start processes of its
    own. A node starts none: it closes its copy, and its forkserver then ends with the
    launcher or host agent that started it."""
    fs = getattr(multiprocessing.forkserver, "_forkserver", None)
    fd = getattr(fs, "_forkserver_alive_fd", None)
    if isinstance(fd, int):
        try:
            os.close(fd)
        except OSError:
            pass
        fs._forkserver_alive_fd = None
    parent = os.getppid()
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):  # not Linux: the launcher's end_processes only
        return
    now = os.getppid()
    if now == 1 or now != parent:  # it ended before the request: init or a subreaper has us
        raise SystemExit(143)


def _terminate(signum: int, frame: Any) -> None:
    raise SystemExit(143)  # unwinds through the node's close(): a robot's motors stop


def main(args: NodeArgs) -> int:
    """Process entry point. A launched node leaves Ctrl-C to its launcher; SIGTERM closes the
    session (and a robot's body) on the way out. Errors are one line and exit status 2."""
    if args.launched:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        # On one machine the launcher is the router and the topology controller: when the
        # nodes ask for more CPU than there is, it must not be the one that waits, or epochs
        # come late and every node falls behind (docs/zenoh.md, "A machine too small").
        os.nice(NODE_NICENESS)
    os.environ.setdefault("ZENOH_RUNTIME", _NODE_RUNTIME)
    signal.signal(signal.SIGTERM, _terminate)
    if args.launched:
        _end_with_parent()
    try:
        code = PackDriver(args).run() if args.pack else (NodeDriver(args).run() or 0)
    except (ZenohError, OSError, zenoh.ZError) as exc:
        who = f"node {args.node}" if args.node >= 0 else "node"
        if args.pack:
            who = f"nodes {args.pack[0]}..{args.pack[-1]}"
        print(f"tartarus {who}: error: {one_line(exc)}", file=sys.stderr)
        code = 2
    if code and args.launched:
        sys.exit(code)
    return code


def end_processes(procs: list[Any], seconds: float) -> None:
    """Join every started process within `seconds`, then SIGTERM, then SIGKILL what is left
    (a second each): no node outlives its run by more than that (backends/reaper.py)."""
    end(procs, seconds)


def check_rebuilds(experiment: Any, spec: bytes, resolve: Callable[[str, bytes], Any]) -> None:
    """Node processes rebuild the experiment from its name: it must name this very class (a
    subclass that kept its parent's name would run the parent there)."""
    try:
        again = resolve(experiment.name, spec)
    except ValueError as exc:
        raise ZenohError(f"experiment {experiment.name!r} cannot be rebuilt: {exc}") from None
    if type(again) is not type(experiment):
        raise ZenohError(
            f"experiment {type(experiment).__name__} is named {experiment.name!r}, which node "
            f"processes take for {type(again).__name__}: give it name = "
            f"'{type(experiment).__module__}:{type(experiment).__qualname__}'"
        )
