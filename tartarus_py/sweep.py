"""A sweep: plan the runs of a SweepConfig, run the missing ones (in parallel), record them.

Results go to `out/`: config.toml (the resolved config), runs.jsonl (a line per finished run).
Running the same sweep with the same `out` resumes it: finished runs are kept, only the
missing ones run. Workers use the forkserver start method (spawn where unavailable) and ignore
SIGINT, so Ctrl-C reaches only the parent, which terminates and joins them (workers.py).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import tomli_w

from tartarus_py.analysis.store import RunWriter, read_runs
from tartarus_py.config import (
    ZENOH_FIELDS,
    ConfigError,
    SweepConfig,
    resolve_ipkts,
    to_toml_mapping,
)
from tartarus_py.emulate import RunSpec, run_one, run_seed
from tartarus_py.workers import run_all

__all__ = ["open_results", "plan", "prepare_out", "run_sweep"]

# What a results folder must agree on to be resumed: everything that changes a run's outcome.
_SHAPE_ONLY = (
    "nodes",
    "schemes",
    "ipkts",
    "runs",
    "jobs",
    "out",
    *(f.name.replace("_", "-") for f in ZENOH_FIELDS),
)


def plan(cfg: SweepConfig) -> list[RunSpec]:
    specs = []
    for n in cfg.nodes:
        for scheme in cfg.schemes:
            counts = (0,) if scheme == "bcast" else resolve_ipkts(cfg.ipkts, n)
            for x in counts:
                for r in range(cfg.runs):
                    specs.append(
                        RunSpec(
                            n,
                            scheme,
                            x,
                            r,
                            cfg.seed,
                            run_seed(cfg.seed, n, r),
                            cfg.params,
                            cfg.backend,
                        )
                    )
    return specs


def open_results(out: Path, mapping: dict[str, Any], shape_only: tuple[str, ...]) -> None:
    """Create or reopen a results folder for the config `mapping` (flat, flag names): a folder
    holding another config (other than in `shape_only` keys) is refused, so results of
    different runs never mix."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"--out {str(out)!r} is not writable: {exc.strerror}") from None
    cfg_path = out / "config.toml"
    if cfg_path.exists():
        try:
            old = tomllib.loads(cfg_path.read_text())
        except (OSError, ValueError):
            old = None
        mine = {k: v for k, v in mapping.items() if k not in shape_only}
        theirs = {k: v for k, v in (old or {}).items() if k not in shape_only}
        if old is None or mine != theirs:
            diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise ConfigError(
                f"--out {str(out)!r} holds a different sweep (differs in: "
                f"{', '.join(diff) or 'config.toml'}); choose another --out"
            )
    cfg_path.write_text(tomli_w.dumps(mapping))


def prepare_out(cfg: SweepConfig, out: Path) -> list[dict[str, Any]]:
    """Create or reopen a results folder; return the rows already in it."""
    open_results(out, to_toml_mapping(cfg), _SHAPE_ONLY)
    runs = out / "runs.jsonl"
    return read_runs(runs) if runs.exists() else []


def _results(cfg: SweepConfig, todo: list[RunSpec]) -> Iterator[tuple[int, dict[str, Any]]]:
    if cfg.backend == "zenoh" and todo:
        from tartarus_py.backends.zenoh_launch import ZenohLauncher

        # Each run is N processes already: runs go one after another, on one router.
        with ZenohLauncher(cfg.zenoh) as launcher:
            for i, spec in enumerate(todo):
                yield i, launcher.run(spec)
        return
    yield from run_all(run_one, todo, cfg.jobs)


def run_sweep(
    cfg: SweepConfig, out: Path, progress: Callable[[int, int], Any] | None = None
) -> list[dict[str, Any]]:
    """Run what is missing from `out` and return every row of the sweep (old and new)."""
    rows = prepare_out(cfg, out)
    specs = plan(cfg)
    done = {(r["nodes"], r["scheme"], r["ipkts"], r["run"]) for r in rows}
    todo = [s for s in specs if s.key not in done]
    bar = progress(len(specs), len(specs) - len(todo)) if progress else None
    # Rows are written in plan order, so the file is the same for any --jobs; rows finished out
    # of order wait in `ahead`, and are written anyway if the sweep stops early.
    ahead: dict[int, dict[str, Any]] = {}
    written = 0
    with RunWriter(out / "runs.jsonl") as writer:
        try:
            for i, row in _results(cfg, todo):
                ahead[i] = row
                if bar is not None:
                    bar.update(1)
                while written in ahead:
                    writer.write(ahead[written])
                    rows.append(ahead.pop(written))
                    written += 1
        finally:
            for i in sorted(ahead):
                writer.write(ahead[i])
                rows.append(ahead[i])
            if bar is not None:
                bar.close()
    keys = {s.key for s in specs}
    return [r for r in rows if (r["nodes"], r["scheme"], r["ipkts"], r["run"]) in keys]
