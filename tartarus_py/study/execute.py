"""Running a study's conditions (docs/study.md, "Running"): every condition at every seed is a
results folder of its own, exactly what `tartarus learn` or `tartarus emulate` writes for the
same parameters (config.toml, runs.jsonl, events.jsonl), under DIR/runs/.

All missing runs of the study go to one pool of watched workers (experiments/workers.py), the
longest first, so a study of many small conditions does not pay a pool per condition and the
two cores stay busy to the end. A run's events are written before its row, each synced, so an
interrupted study resumes with the runs it finished (the row is what marks a run done).
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tartarus_py.config import (
    ZENOH_FIELDS,
    LearnConfig,
    SweepConfig,
    learn_to_toml_mapping,
    to_toml_mapping,
)
from tartarus_py.config.executor import Executor
from tartarus_py.experiments.orgate.runs import plan, probe_run, row_key, run_one
from tartarus_py.experiments.robots.experiment import row_key as learn_row_key
from tartarus_py.experiments.robots.runs import plan_learn, probe_learn, read_events, run_learn
from tartarus_py.experiments.sweep import Results, locked, open_results
from tartarus_py.experiments.workers import run_all
from tartarus_py.results.store import LEARN_REQUIRED, REQUIRED, RunWriter, complete_rows
from tartarus_py.study.protocol import Condition, check_condition

__all__ = ["Unit", "prepare", "run_units"]

# What a folder written before a parameter existed is taken to hold (sweep.open_results).
EMULATE_DEFAULTS = to_toml_mapping(SweepConfig())
LEARN_DEFAULTS = learn_to_toml_mapping(LearnConfig())

# --runs N: fewer runs of the same folders. Studies run on sim, which the zenoh settings do not
# touch: a folder written before one of them existed (--nodes-per-process) resumes.
_SHAPE_ONLY = (
    "runs",
    "jobs",
    "executor",
    "out",
    "watch",
    *(f.name.replace("_", "-") for f in ZENOH_FIELDS),
)


@dataclass
class Unit:
    """One condition at one base seed, and its results folder."""

    condition: Condition
    seed: int
    folder: Path
    specs: list[Any]
    results: Results
    _rows: Any = field(default=None, repr=False)
    _incomplete: int = 0
    _events: Any = field(default=None, repr=False)

    @property
    def learn(self) -> bool:
        return self.condition.experiment == "learn"

    def rows(self) -> list[dict[str, Any]]:
        """The rows of this unit's runs that completed as planned (of `runs` runs: a bigger
        folder may hold more), read once: call it when the runs are done."""
        if self._rows is None:
            keys = {s.key for s in self.specs}
            mine = [r for r in self.results.rows() if self.results.key(r) in keys]
            kept, self._incomplete = complete_rows(mine)
            self._rows = sorted(kept, key=lambda r: r["run"])
        return self._rows

    def incomplete(self) -> int:
        """How many of its runs did not complete as planned (no claim uses them)."""
        self.rows()
        return self._incomplete

    def events(self) -> dict[int, dict[int, list[dict[str, Any]]]]:
        """{run: {robot: event records in iteration order}} (learning runs), read once."""
        if self._events is None:
            self._events = self._read_events()
        return self._events

    def _read_events(self) -> dict[int, dict[int, list[dict[str, Any]]]]:
        out: dict[int, dict[int, list]] = defaultdict(lambda: defaultdict(list))
        if self.learn:
            for e in read_events(self.folder / "events.jsonl"):
                out[e["run"]][e["robot"]].append(e)
        for robots in out.values():
            for evs in robots.values():
                evs.sort(key=lambda e: e["iteration"])
        return out


def folder_name(name: str, seed: int) -> str:
    """A condition's folder: its name made safe for a path, and the seed."""
    safe = re.sub(r"[^A-Za-z0-9._=-]+", ".", name).strip(".")
    return f"{safe}@{seed}"


def prepare(conditions: list[Condition], seeds: tuple[int, ...], out: Path) -> list[Unit]:
    """Open (or reopen) the folder of every condition at every seed."""
    units = []
    for cond in conditions:
        for seed in seeds:
            cfg = check_condition(cond, seed)
            folder = out / "runs" / folder_name(cond.name, seed)
            if cond.experiment == "learn":
                specs: list[Any] = plan_learn(cfg)
                open_results(folder, learn_to_toml_mapping(cfg), _SHAPE_ONLY, LEARN_DEFAULTS)
                results = Results(folder, LEARN_REQUIRED, learn_row_key, events=True)
            else:
                specs = plan(cfg)
                open_results(folder, to_toml_mapping(cfg), _SHAPE_ONLY, EMULATE_DEFAULTS)
                results = Results(folder, REQUIRED, row_key)
            units.append(Unit(cond, seed, folder, specs, results))
    return units


class _Run:
    """A picklable run function: (kind, spec) -> (row, event records)."""

    def __call__(self, item: tuple[str, Any]) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        kind, spec = item
        if kind == "learn":
            return run_learn(spec)
        return run_one(spec), []

    def probe(self, item: tuple[str, Any]) -> None:
        """Build node 0 of the item's run and no more (a Dask worker shows it can)."""
        kind, spec = item
        probe_learn(spec) if kind == "learn" else probe_run(spec)


def missing(units: list[Unit]) -> list[tuple[int, Any]]:
    """(unit index, spec) of every run not yet in its folder."""
    todo = []
    for i, u in enumerate(units):
        done = u.results.done()
        todo += [(i, s) for s in u.specs if s.key not in done]
    return todo


def run_units(
    units: list[Unit],
    jobs: int,
    progress: Callable[[int, int], Any] | None = None,
    executor: Executor | None = None,
) -> int:
    """Run every missing run (on `executor`: the pool by default); return how many ran."""
    todo = sorted(missing(units), key=lambda t: -t[1].cost)  # the long ones first (`Spec`)
    total = sum(len(u.specs) for u in units)
    bar = progress(total, total - len(todo)) if progress else None
    items = [("learn" if units[i].learn else "emulate", spec) for i, spec in todo]
    with ExitStack() as stack:
        for folder in dict.fromkeys(u.folder for u in units):  # no second study writes here
            stack.enter_context(locked(folder))
        writers: dict[int, tuple[RunWriter, RunWriter | None]] = {}

        def writer(i: int) -> tuple[RunWriter, RunWriter | None]:
            if i not in writers:
                u = units[i]
                ev = stack.enter_context(RunWriter(u.results.events)) if u.learn else None
                writers[i] = (stack.enter_context(RunWriter(u.results.runs)), ev)
            return writers[i]

        try:
            for k, (row, events) in run_all(_Run(), items, jobs, executor):
                rows_w, ev_w = writer(todo[k][0])
                if ev_w is not None:  # a run's events first: a row is there only with them
                    for e in events:
                        ev_w.write_nosync(e)
                    ev_w.sync()
                rows_w.write(row)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    return len(todo)
