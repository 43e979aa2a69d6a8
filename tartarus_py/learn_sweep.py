"""`tartarus learn`'s set of runs: plan them, run the missing ones in parallel, record them.

Results go to `out/`: config.toml (the resolved config), runs.jsonl (a row per finished run),
events.jsonl (one record per robot iteration: antibody, event, fitness, concentration,
epitope). The same command with the same `--out` resumes: finished runs are kept.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from tartarus_py.analysis.store import LEARN_REQUIRED, RunWriter, read_runs
from tartarus_py.config import LearnConfig, learn_to_toml_mapping
from tartarus_py.learn import LearnSpec, learn_seed, resolve, run_learn
from tartarus_py.sweep import open_results
from tartarus_py.workers import run_all

__all__ = ["plan_learn", "read_events", "run_learn_sweep"]

_SHAPE_ONLY = ("runs", "jobs", "out")


def plan_learn(cfg: LearnConfig) -> list[LearnSpec]:
    """Runs 0..R-1, for one controller or (--controller both) the two, paired by seed."""
    p = cfg.params
    controllers = ("immune", "single") if p.controller == "both" else (p.controller,)
    return [
        LearnSpec(resolve(p, c), c, r, cfg.seed, learn_seed(cfg.seed, r))
        for r in range(cfg.runs)
        for c in controllers
    ]


def read_events(path: Path) -> list[dict[str, Any]]:
    """events.jsonl records, the last one kept where a run was restarted."""
    if not path.exists():
        return []
    seen = {
        (e["controller"], e["run"], e["robot"], e["iteration"]): e
        for e in read_runs(path, ("controller", "run", "robot", "iteration"))
    }
    return list(seen.values())


def run_learn_sweep(
    cfg: LearnConfig, out: Path, progress: Callable[[int, int], Any] | None = None
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run what is missing from `out`; return every row and event record of the sweep."""
    specs = plan_learn(cfg)  # resolves (and so checks) the parameters first
    open_results(out, learn_to_toml_mapping(cfg), _SHAPE_ONLY)
    runs_path, events_path = out / "runs.jsonl", out / "events.jsonl"
    rows = read_runs(runs_path, LEARN_REQUIRED) if runs_path.exists() else []
    done = {(r["controller"], r["run"]) for r in rows}
    todo = [s for s in specs if s.key not in done]
    bar = progress(len(specs), len(specs) - len(todo)) if progress else None
    with RunWriter(events_path) as ev_writer, RunWriter(runs_path) as writer:
        try:
            for _, (row, events) in run_all(run_learn, todo, cfg.jobs):
                for e in events:  # the run's events first: a row is only there when they are
                    ev_writer.write_nosync(e)
                ev_writer.sync()
                writer.write(row)
                rows.append(row)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    keys = {s.key for s in specs}
    rows = [r for r in rows if (r["controller"], r["run"]) in keys]
    events = [e for e in read_events(events_path) if (e["controller"], e["run"]) in keys]
    return rows, events
