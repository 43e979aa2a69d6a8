"""Worker processes for a set of runs, watched so that none can hang or outlive it.

Each worker takes (index, RunSpec) tasks from a queue and returns rows. The parent polls the
result queue with a timeout and checks every worker's exit code, so a worker killed from
outside (OOM killer, SIGKILL) is reported instead of waited for. Workers ignore SIGINT: Ctrl-C
reaches the parent, which terminates them (then kills any that linger) within a bounded time.
Start method: forkserver with the emulator preloaded (spawn where forkserver is missing).

A worker does not run the caller's main script unless the work needs it (`_main_hidden`):
multiprocessing re-runs it in every new process, and a script without an
`if __name__ == "__main__":` guard, or one read from standard input, would start its sweep
again there and die (docs/api.md, "Where the API runs").
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import queue
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

from tartarus_py.backends.reaper import end
from tartarus_py.core.errors import TartarusError

if TYPE_CHECKING:
    from tartarus_py.config.executor import Executor

__all__ = ["WorkerDied", "run_all", "run_parallel"]

_JOIN_S = 5.0


class WorkerDied(TartarusError, RuntimeError):
    """A worker process ended without returning its run."""


def _context() -> Any:
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["tartarus_py.experiments.preload"])
        return ctx
    return mp.get_context("spawn")


_HIDING = threading.RLock()  # one sweep at a time hides and restores the main module


def _refers_to_main(work: Any) -> bool:
    """Whether `work` (the function and its items) names something of the main script,
    which a worker can only find by running it; True when that cannot be told here (a lock
    or a queue pickles only as a process starts)."""
    try:
        return b"__main__" in pickle.dumps(work)
    except Exception:  # noqa: BLE001 - whatever pickling refuses: keep multiprocessing's way
        return True


@contextmanager
def _main_hidden(fn: Callable[[Any], Any], items: Sequence[Any] = ()) -> Iterator[bool]:
    """While processes start: the main module's name and path out of multiprocessing's
    sight, so that neither the forkserver nor a worker runs it, unless the work refers to
    something defined there (an experiment class of the caller's script, say), which a
    worker can only find by running it. Yields whether the workers run it."""
    with _HIDING:
        main = sys.modules.get("__main__")
        if main is None or _refers_to_main((fn, list(items))):
            yield main is not None and getattr(main, "__file__", "<stdin>") != "<stdin>"
            return
        saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if k in main.__dict__}
        main.__dict__.pop("__file__", None)
        main.__spec__ = None
        try:
            yield False
        finally:
            main.__dict__.pop("__spec__", None)
            main.__dict__.update(saved)


def _work(fn: Callable[[Any], Any], tasks: Any, results: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for index, item in iter(tasks.get, None):
        try:
            results.put((index, fn(item), None))
        except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
            results.put((index, None, f"{type(exc).__name__}: {exc}"))


def run_all(
    fn: Callable[[Any], Any], items: Sequence[Any], jobs: int, executor: Executor | None = None
) -> Iterator[tuple[int, Any]]:
    """Yield (index, fn(item)) for every item: on a Dask cluster with a dask `executor`
    (cluster.py); else in this process for one job (0: one per core) or one item, else in
    watched workers (in any order)."""
    if executor is not None and executor.kind == "dask":
        from tartarus_py.experiments.cluster import run_dask

        yield from run_dask(fn, items, jobs, executor)
        return
    jobs = jobs or os.cpu_count() or 1
    if jobs <= 1 or len(items) <= 1:
        for i, item in enumerate(items):
            yield i, fn(item)
    else:
        yield from run_parallel(fn, items, jobs)


def run_parallel(
    fn: Callable[[Any], Any], items: Sequence[Any], jobs: int
) -> Iterator[tuple[int, Any]]:
    """Yield (index, fn(item)) as workers finish them, in any order."""
    ctx = _context()
    tasks, results = ctx.Queue(), ctx.Queue()
    for i, item in enumerate(items):
        tasks.put((i, item))
    n = max(1, min(jobs, len(items)))
    for _ in range(n):
        tasks.put(None)
    procs = [ctx.Process(target=_work, args=(fn, tasks, results), daemon=True) for _ in range(n)]
    try:
        with _main_hidden(fn, items) as runs_main:
            for p in procs:
                p.start()
        # The caller's script, run again in each worker, may start its sweep there too.
        guard = (
            "; a script that gives the sweep its own classes must start it under `if __name__ "
            '== "__main__":`, as the workers run the script to find them'
            if runs_main
            else ""
        )
        left = len(items)
        while left:
            try:
                index, value, error = results.get(timeout=0.25)
            except queue.Empty:
                dead = [p.exitcode for p in procs if p.exitcode not in (None, 0)]
                if dead or all(p.exitcode == 0 for p in procs):
                    code = dead[0] if dead else 0
                    how = f"signal {-code}" if code < 0 else f"exit code {code}"
                    raise WorkerDied(f"a worker process died ({how}) mid-sweep{guard}") from None
                continue
            if error is not None:
                raise WorkerDied(f"a run failed in a worker: {error}")
            left -= 1
            yield index, value
    finally:
        end(procs, _JOIN_S, terminate=True)  # a process never started is skipped
        for q in (tasks, results):
            q.cancel_join_thread()
            q.close()
