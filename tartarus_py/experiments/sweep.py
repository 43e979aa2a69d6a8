"""Sets of runs into a results folder, for every experiment: plan order, resume, either backend.

A results folder holds config.toml (the resolved config), runs.jsonl (a row per finished run)
and, for learning runs, events.jsonl (a record per robot iteration). The same command with the
same folder resumes: finished runs are kept, only the missing ones run; a folder holding
another configuration is refused and left untouched. Rows are written in plan order whatever
finishes first, each after its events, so an interrupted set leaves complete lines; a row is
never written twice. On the sim backend runs go to watched worker processes (workers.py); on
zenoh one after another, each its own swarm of processes, through one launcher.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
import tempfile
import tomllib
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import tomli_w

from tartarus_py.config import ENVIRONMENT, ConfigError, ZenohSettings
from tartarus_py.experiments.workers import run_all
from tartarus_py.results.store import (
    RunWriter,
    atomic,
    inside,
    one_per_run,
    open_append,
    read_runs,
)

__all__ = ["Results", "execute", "locked", "open_results", "save_trace", "zenoh_runs"]

# A run function: spec (and, on zenoh, the launcher's run) -> (row, event records).
RunFn = Callable[..., tuple[dict[str, Any], list[dict[str, Any]]]]
Runs = Callable[[list[Any]], Iterator[tuple[int, tuple[dict, list]]]]

# Imported by the zenoh launcher's forkserver before it forks node processes.
PRELOAD = ("tartarus_py.experiments.preload",)


def save_trace(path: Path, record: Any, row: dict[str, Any], meta: dict[str, Any]) -> str:
    """Write a run's trace (--trace) beside its results; returns its path relative to the
    results folder, for the row's `trace` field (docs/traces.md)."""
    from tartarus_py._version import __version__
    from tartarus_py.results.tracefile import write_trace

    head = {
        **meta,
        "tartarus": __version__,
        "backend": record.backend,
        "nodes": record.nodes,
        "end_time": record.end_time,
        "row": {k: v for k, v in row.items() if k not in ("curve", "robots_detail")},
    }
    write_trace(path, record.trace, head)
    return f"{path.parent.name}/{path.name}"


def open_results(
    out: Path,
    mapping: dict[str, Any],
    shape_only: tuple[str, ...],
    defaults: dict[str, Any] | None = None,
) -> None:
    """Create or reopen a results folder for the config `mapping` (flat, flag names): a folder
    holding another config (other than in `shape_only` keys) is refused, so results of
    different runs never mix. A key the folder's config.toml lacks is no difference when
    `mapping` holds its value in `defaults`: the folder was written before that parameter
    existed, and a new parameter's default is the behaviour from before it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        # A new file of a random name (O_EXCL): a planted link is never written through.
        fd, probe = tempfile.mkstemp(dir=out, prefix=".write-test.")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r} is not writable: {exc.strerror}") from None
    cfg_path = out / "config.toml"
    if (out / "runs.jsonl").exists() and not cfg_path.exists():
        raise ConfigError(
            f"--out {str(out)!r} holds runs.jsonl but no config.toml, so its runs cannot be "
            "told from another sweep's; choose another --out"
        )
    if cfg_path.exists():
        try:
            old = tomllib.loads(cfg_path.read_text())
        except (OSError, ValueError, RecursionError):
            old = None
        # [environment] says which machine wrote it; another machine makes the same rows
        skip = (*shape_only, ENVIRONMENT)
        mine = {k: v for k, v in mapping.items() if k not in skip}
        theirs = {k: v for k, v in (old or {}).items() if k not in skip}
        if old is not None:
            for k, v in (defaults or {}).items():
                if k not in theirs and mine.get(k) == v:
                    theirs[k] = v
        if old is None or mine != theirs:
            diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise ConfigError(
                f"--out {str(out)!r} holds a different sweep (differs in: "
                f"{', '.join(diff) or 'config.toml'}); choose another --out"
            )
    for sub in ("runs.jsonl", "events.jsonl", "summary.csv", "traces"):
        inside(out / sub)  # a link there is refused before anything is written
    with atomic(cfg_path) as tmp:
        tmp.write_text(tomli_w.dumps({**mapping, ENVIRONMENT: environment()}))


def environment() -> dict[str, Any]:
    """What machine wrote a results folder (config.toml's [environment] table): versions of
    Python, numpy, its BLAS and SIMD, the C library. Rows do not depend on any of them
    (docs/interpretations.md, "Seeds and reproducibility"), so a folder resumes on another
    machine; the table says where its rows were made."""
    import platform

    import numpy as np
    import scipy

    from tartarus_py._version import __version__

    info = np.show_config(mode="dicts")
    blas = info.get("Build Dependencies", {}).get("blas", {})
    simd = info.get("SIMD Extensions", {})
    return {
        "tartarus_py": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": f"{blas.get('name', '?')} {blas.get('version', '?')}",
        "blas_config": str(blas.get("openblas configuration", "")),
        "simd": " ".join(simd.get("found", [])),
        "libc": " ".join(platform.libc_ver()),
        "machine": platform.machine(),
        "system": platform.system(),
    }


class Results:
    """The runs.jsonl (and events.jsonl, with `events`) of a results folder."""

    def __init__(
        self,
        out: Path,
        required: tuple[str, ...],
        key: Callable[[dict[str, Any]], tuple],
        events: bool = False,
    ) -> None:
        self.out, self.required, self.key = out, required, key
        self.runs = out / "runs.jsonl"
        self.events = out / "events.jsonl" if events else None

    def rows(self) -> list[dict[str, Any]]:
        """One row per run: its first complete one, else its last (a run that did not complete
        as planned is made again on resume, and its old row stays in the file)."""
        if not self.runs.exists():
            return []
        return one_per_run(read_runs(self.runs, self.required), self.key)

    def done(self) -> set[tuple]:
        """The runs that completed as planned."""
        return {self.key(r) for r in self.rows() if r.get("complete", True)}


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold `out`'s lock while writing into it: a second sweep on the same folder is refused
    (the lock dies with its process, so a killed sweep leaves none behind)."""
    fh = open_append(out / ".lock")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise ConfigError(
            f"--out {str(out)!r} is being written by another sweep; wait for it to finish or "
            "choose another --out"
        ) from None
    try:
        yield
    finally:
        fh.close()


def execute(
    results: Results,
    specs: Sequence[Any],
    runs: Runs | tuple[RunFn, int] | tuple[RunFn, int, Any],
    progress: Callable[[int, int], Any] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run the specs missing from `results` and return (every row of `specs`, the events
    newly recorded). `runs`: (run function, jobs[, executor]) for the sim backend's workers
    or a Dask cluster, or a function of the specs to do (`zenoh_runs`)."""
    rows = results.rows()
    done = results.done()
    todo = [s for s in specs if s.key not in done]
    if isinstance(runs, tuple):
        fn, jobs, *executor = runs
        runs = lambda items: run_all(fn, items, jobs, *executor)  # noqa: E731
    bar = progress(len(specs), len(specs) - len(todo)) if progress else None
    events: list[dict[str, Any]] = []
    ahead: dict[int, tuple[dict, list]] = {}
    written = 0
    with ExitStack() as stack:
        stack.enter_context(locked(results.out))
        writer = stack.enter_context(RunWriter(results.runs))
        ev_writer = stack.enter_context(RunWriter(results.events)) if results.events else None

        def record(row: dict[str, Any], evs: list[dict[str, Any]]) -> None:
            if ev_writer is not None:  # a run's events first: a row is there only with them
                for e in evs:
                    ev_writer.write_nosync(e)
                ev_writer.sync()
                events.extend(evs)
            writer.write(row)
            rows.append(row)

        try:
            if todo:
                for i, result in runs(todo):
                    ahead[i] = result
                    if bar is not None:
                        bar.update(1)
                    while written in ahead:
                        # Taken out before it is written: an interruption inside the write
                        # must not leave it to be written again below.
                        row, evs = ahead.pop(written)
                        written += 1
                        record(row, evs)
        finally:
            for i in sorted(ahead):
                record(*ahead.pop(i))
            if bar is not None:
                bar.close()
    keys = {s.key for s in specs}
    return [r for r in results.rows() if results.key(r) in keys], events


def waiting(run: str, endpoint: str, count: int) -> None:
    """Tell the user, on stderr, how nodes join a run that waits for them."""
    nodes = "node" if count == 1 else "nodes"
    print(
        f"tartarus: run {run} waits for {count} {nodes} to join: on each, run "
        f"`tartarus node --connect {endpoint}` (with --body nxt on a robot)",
        file=sys.stderr,
        flush=True,
    )


def zenoh_runs(fn: RunFn, z: ZenohSettings, watch: int | None = None) -> Runs:
    """Run specs one after another on one zenoh launcher (each run is N processes already):
    `fn(spec, launcher.run)`; with `watch` (a port) the launcher serves their live page."""

    def runs(todo: list[Any]) -> Iterator[tuple[int, tuple[dict, list]]]:
        from tartarus_py.backends.zenoh.launcher import ZenohLauncher
        from tartarus_py.experiments import resolve

        sizes = sorted({spec.nodes for spec in todo})  # core/experiment.py `Spec`
        nodes = max(sizes, default=0)
        with ZenohLauncher(
            z,
            resolve=resolve,
            preload=PRELOAD,
            notify=waiting,
            nodes=nodes,
            sizes=sizes,
            watch=watch,
        ) as launcher:
            for i, spec in enumerate(todo):
                yield i, fn(spec, launcher.run)

    return runs
