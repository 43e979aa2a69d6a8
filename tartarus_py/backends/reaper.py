"""One way to end the processes tartarus-py starts (docs/architecture.md, "Processes"):
each is asked to end (or given until `grace` to end by itself), then SIGTERM, then SIGKILL,
and joined by its PID, every step within a bounded time. It takes `multiprocessing`
processes and `subprocess.Popen`s alike; `stop_forkserver` ends the forkserver that worker
and node processes are forked from, so a command leaves no process behind when it returns.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Iterable
from typing import Any

__all__ = ["STEP_S", "end", "stop_forkserver"]

STEP_S = 1.0  # how long SIGTERM, and then SIGKILL, are given to take effect


def _alive(p: Any) -> bool:
    return p.poll() is None if isinstance(p, subprocess.Popen) else p.is_alive()


def _join(p: Any, seconds: float) -> None:
    if isinstance(p, subprocess.Popen):
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(max(0.0, seconds))
    else:
        p.join(max(0.0, seconds))


def end(procs: Iterable[Any], grace: float, *, terminate: bool = False) -> None:
    """End every started process of `procs`: within `grace` seconds by itself (with
    `terminate`: SIGTERM at once, and `grace` to act on it), then SIGTERM, then SIGKILL, a
    `STEP_S` each; every one is joined."""
    started = [p for p in procs if p.pid is not None]
    if terminate:
        for p in started:
            if _alive(p):
                p.terminate()
    deadline = time.monotonic() + grace
    for p in started:
        _join(p, deadline - time.monotonic())
    for step in (lambda p: p.terminate(), lambda p: p.kill()):
        late = [p for p in started if _alive(p)]
        for p in late:
            with contextlib.suppress(ProcessLookupError):
                step(p)
        deadline = time.monotonic() + STEP_S
        for p in late:
            _join(p, deadline - time.monotonic())


def stop_forkserver(timeout: float = 5.0) -> None:
    """End this process' multiprocessing forkserver, if one runs, and reap it within
    `timeout` (SIGKILL after it). multiprocessing keeps it until the interpreter exits and
    then does not wait for it: without this a command returns with it still running."""
    from multiprocessing import forkserver

    server = forkserver._forkserver  # noqa: SLF001 - the module's one instance
    pid = server._forkserver_pid  # noqa: SLF001
    if pid is None:
        return
    with server._lock:  # noqa: SLF001
        if server._forkserver_alive_fd is not None:  # noqa: SLF001
            os.close(server._forkserver_alive_fd)  # noqa: SLF001 - its signal to exit
            server._forkserver_alive_fd = None  # noqa: SLF001
        deadline = time.monotonic() + timeout
        while True:
            try:
                done, _ = os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:
                break
            if done or time.monotonic() > deadline:
                if not done:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)
                    with contextlib.suppress(ChildProcessError):
                        os.waitpid(pid, 0)
                break
            time.sleep(0.01)
        server._forkserver_pid = None  # noqa: SLF001
        address = server._forkserver_address  # noqa: SLF001
        server._forkserver_address = None  # noqa: SLF001
        if address and not address.startswith("\0"):
            with contextlib.suppress(OSError):
                os.unlink(address)
