"""A set of runs on a Dask cluster: `--executor dask` or `dask=ADDRESS` (docs/scaling.md,
"Sweeps on a cluster").

The same runs as the worker pool (workers.py), as Dask tasks: on a LocalCluster started here
for the sweep (one single-threaded worker process per job, on loopback, with private TLS
certificates so that no other user's process can talk to it), or on the workers of a running
scheduler. Before any run every worker must have this tartarus-py version and load the runs'
code (`Probes`): a cluster that cannot is refused in one line. Each task returns its run's
result as JSON text, which is all a row is: only the sweep's process writes the results
folder, and it decodes what comes back as data. A task whose worker dies is run again on
another (Dask's `allowed-failures`); each future's result is taken once, so a run is written
once. With no worker left for NO_WORKER_S, the sweep ends in one line instead of waiting.
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import socket
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from typing import Any, Protocol, runtime_checkable

from tartarus_py._version import __version__
from tartarus_py.config import ConfigError
from tartarus_py.config.executor import Executor
from tartarus_py.core.errors import one_line
from tartarus_py.experiments.workers import WorkerDied

__all__ = ["CONNECT_S", "NO_WORKER_S", "Probes", "run_dask"]

CONNECT_S = 5.0  # a scheduler that does not answer within this is refused (reached: a handshake)
NO_WORKER_S = 60.0  # the sweep waits this long for a worker when it has none
_POLL_S = 0.5
_CLOSE_S = 10.0


@runtime_checkable
class Probes(Protocol):
    """A run function that can check, on a worker, that it can make `spec`'s run there
    (its experiment builds and its plugins load) without running it."""

    def probe(self, spec: Any) -> None: ...


def _task(fn: Callable[[Any], Any], item: Any) -> str:
    """One run on a worker: its result as JSON, or the one line of what went wrong."""
    try:
        return json.dumps({"ok": fn(item)}, separators=(",", ":"))
    except Exception as exc:  # noqa: BLE001 - reported to the sweep as one line
        return json.dumps({"error": f"{type(exc).__name__}: {exc}"})


def _probe(fn: Any, item: Any) -> str:
    """What a worker says of the sweep's code, as JSON: its tartarus-py version, and '' if it
    can make `item`'s run, else why."""
    try:
        if isinstance(fn, Probes):
            fn.probe(item)
        error = ""
    except Exception as exc:  # noqa: BLE001 - said in one line
        error = f"cannot make the runs: {type(exc).__name__}: {exc}"
    return json.dumps({"version": __version__, "error": error})


def _connect(executor: Executor, jobs: int, stack: ExitStack) -> Any:
    from distributed import Client, LocalCluster

    quiet = logging.CRITICAL  # its processes' logs (workers: cluster_worker.py)
    if not executor.address:
        n = jobs or os.cpu_count() or 1
        cluster = stack.enter_context(
            LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                security=True,  # temporary certificates: a private cluster
                dashboard_address=None,
                silence_logs=quiet,
                preload=["tartarus_py.experiments.cluster_worker"],  # Ctrl-C, logs: the sweep's
            )
        )
        return stack.enter_context(Client(cluster, set_as_default=False))
    where = f"--executor dask={executor.address}"
    if executor.address.startswith("tls://"):
        import dask

        tls = "distributed.comm.tls."
        keys = ("ca-file", "client.cert", "client.key")
        unset = [k for k in keys if not dask.config.get(tls + k)]
        if unset:  # else Dask fails deep inside, and its half-made client hangs at exit
            raise ConfigError(
                f"{where}: Dask's TLS settings give this client no {', '.join(unset)} "
                f'({tls}*: docs/scaling.md, "Sweeps on a cluster")'
            )
    host, _, port = executor.address.split("://", 1)[1].rpartition(":")
    try:  # a port nobody listens on is said at once, where Dask retries until its timeout
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_S).close()
    except OSError as exc:
        why = exc.strerror or type(exc).__name__
        raise ConfigError(f"{where}: no Dask scheduler answers there ({why})") from None
    for name in ("distributed.client", "distributed.comm", "distributed.core"):
        logging.getLogger(name).setLevel(logging.CRITICAL)  # its own traceback: said in one line
    try:
        client = Client(executor.address, timeout=CONNECT_S, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 - refused, timed out, a TLS handshake: one line
        why = one_line(exc)
        raise ConfigError(f"{where}: no Dask scheduler answers there ({why[:200]})") from None
    return stack.enter_context(client)


def _check(client: Any, executor: Executor, fn: Any, items: Sequence[Any]) -> None:
    """Refuse, in one line, a cluster with no worker, or a worker that cannot make the runs."""
    where = f"dask={executor.address}" if executor.address else "dask"
    try:
        client.wait_for_workers(1, timeout=NO_WORKER_S)
    except TimeoutError:
        raise ConfigError(
            f"--executor {where}: no Dask worker joined within {NO_WORKER_S:g} s"
        ) from None
    versions = client.get_versions(packages=["tartarus_py"])
    mine = versions["client"]["packages"].get("tartarus_py")
    for worker, info in sorted(versions.get("workers", {}).items()):
        if mine and not ((info or {}).get("packages") or {}).get("tartarus_py"):
            raise ConfigError(
                f"--executor {where}: the Dask worker at {worker} has no tartarus-py: install "
                f"tartarus-py {__version__} on every worker"
            )
    kinds: dict[Any, Any] = {}
    for item in items:  # one of each kind of run (a study's: emulations and learning runs)
        kind = item[0] if isinstance(item, tuple) and isinstance(item[0], str) else None
        kinds.setdefault((type(item), kind), item)
    for item in kinds.values():
        said = client.run(_probe, fn, item, on_error="return")
        for worker, what in sorted(said.items()):
            try:
                answer = json.loads(what)
                theirs, error = str(answer["version"]), str(answer["error"])
            except (TypeError, ValueError, KeyError):  # the probe did not even load there
                detail = f"{type(what).__name__}: {what}"[:300]
                theirs, error = __version__, f"cannot make the runs: {detail}"
            if theirs != __version__:
                error = f"has tartarus-py {theirs}, this sweep {__version__}"
            if error:
                raise ConfigError(f"--executor {where}: the Dask worker at {worker} {error}")


def _decode(text: Any) -> Any:
    """A task's answer, as data: its result, or WorkerDied with its one line."""
    try:
        answer = json.loads(text)
        if not isinstance(answer, dict) or not ({"ok"} == set(answer) or {"error"} == set(answer)):
            raise ValueError("not an answer")
    except (TypeError, ValueError):
        raise WorkerDied("a Dask worker returned something that is not a run's result") from None
    if "error" in answer:
        raise WorkerDied(f"a run failed in a worker: {answer['error']}")
    return answer["ok"]


def run_dask(
    fn: Callable[[Any], Any], items: Sequence[Any], jobs: int, executor: Executor
) -> Iterator[tuple[int, Any]]:
    """Yield (index, fn(item)) for every item, as the cluster's workers finish them."""
    from distributed import as_completed

    with ExitStack() as stack:
        client = _connect(executor, jobs, stack)
        stack.enter_context(client.as_current())  # this sweep's, never the process default
        _check(client, executor, fn, items)
        tag = secrets.token_hex(4)  # keys of this sweep, not another client's
        futures = {
            client.submit(_task, fn, item, key=f"tartarus-{tag}-{i}", pure=False): i
            for i, item in enumerate(items)
        }
        pending, alone_since, looked = set(futures), None, 0.0
        finished = as_completed(futures)
        try:
            while pending:
                batch = finished.next_batch(block=False)
                if not batch:
                    time.sleep(_POLL_S / 5)
                lost: list[WorkerDied] = []  # said after the batch's good results are kept
                for fut in batch:
                    pending.discard(fut)
                    try:
                        result = _decode(fut.result())
                    except WorkerDied as exc:
                        lost.append(exc)
                        continue
                    except Exception as exc:  # noqa: BLE001 - KilledWorker, a lost scheduler
                        lost.append(WorkerDied(f"a run was lost on the cluster: {exc}"))
                        continue
                    yield futures[fut], result
                if lost:
                    raise lost[0]
                if time.monotonic() - looked < _POLL_S:
                    continue
                looked = time.monotonic()
                if client.scheduler_info().get("workers"):
                    alone_since = None
                elif (alone_since := alone_since or looked) < looked - NO_WORKER_S:
                    raise WorkerDied(f"no Dask worker left for {NO_WORKER_S:g} s mid-sweep")
        finally:
            client.cancel(list(pending), force=True)
            client.close(timeout=_CLOSE_S)
