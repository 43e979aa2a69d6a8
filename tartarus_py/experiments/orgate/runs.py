"""Runs of the OR-gate sharing experiment: one run on a backend, and `tartarus emulate`'s sweep.

`run_one` builds the run's experiment, drives it on the sim backend (or on the runner it is
given: a zenoh launcher) and returns its runs.jsonl row. `plan` lists the runs of a
SweepConfig; `run_sweep` runs the missing ones into a results folder (experiments/sweep.py).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tartarus_py.backends.sim import SimBackend
from tartarus_py.config import (
    AXES,
    ZENOH_FIELDS,
    SweepConfig,
    resolve_ipkts,
    to_toml_mapping,
)
from tartarus_py.config.executor import parse_executor
from tartarus_py.core import plugins
from tartarus_py.core.errors import one_line
from tartarus_py.core.interpreter import Trace
from tartarus_py.core.record import RunRecord
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.experiments.base import policy_programs
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec, ipkt_hosts
from tartarus_py.experiments.rows import build_row
from tartarus_py.experiments.sweep import (
    Results,
    execute,
    open_results,
    save_trace,
    zenoh_runs,
)
from tartarus_py.results.metrics import convergence, lineage
from tartarus_py.results.store import REQUIRED
from tartarus_py.results.variants import variant

__all__ = [
    "LINEAGE_KEYS",
    "SHAPE_ONLY",
    "lineage_measures",
    "orgate_row",
    "plan",
    "probe_run",
    "row_key",
    "run_one",
    "run_sweep",
]

LINEAGE_KEYS = (
    "t90_lineage",
    "eta_lineage",
    "censored_lineage",
    "families",
    "largest_family",
    "solved_by_sharing",
    "lineage_dropped",
)
"""The lineage measures of a row (docs/results.md), after t_first, t90, eta and censored."""

# What a results folder must agree on to be resumed: everything that changes a run's outcome.
SHAPE_ONLY = (
    "nodes",
    "schemes",
    "ipkts",
    "runs",
    "jobs",
    "executor",
    "out",
    "trace",
    "watch",
    *AXES,  # a variant added or left out runs or keeps its own runs (rows say their variant)
    *(f.name.replace("_", "-") for f in ZENOH_FIELDS),
)


def orgate_row(spec: RunSpec, record: RunRecord) -> dict[str, Any]:
    """The runs.jsonl row of a finished OR-gate run, from either backend."""
    p = spec.params
    identity = {
        "nodes": spec.nodes,
        "scheme": spec.scheme,
        "ipkts": spec.ipkts,
        "run": spec.run,
        "seed": spec.seed,
        "run_seed": spec.run_seed,
    }
    plain = convergence(record.curve, spec.nodes, p.solved_share)
    measures = {**plain, **lineage_measures(record, p.solved_share, plain["t_first"])}
    return build_row(identity, p, record, {**measures, "curve": record.curve})


def lineage_measures(record: RunRecord, share: float, t_first: float | None) -> dict[str, Any]:
    """Convergence through sharing from the nodes' lineage logs (results/metrics.py); every
    value None if no node kept one (a learner without `lineage`, docs/extending.md)."""
    logs = {i: r.result["lineage"] for i, r in record.reports.items() if "lineage" in r.result}
    if not logs:
        return dict.fromkeys(LINEAGE_KEYS)
    dropped = sum(r.result.get("lineage_dropped", 0) for r in record.reports.values())
    return {**lineage(logs, record.nodes, share, t_first), "lineage_dropped": dropped}


def run_one(
    spec: RunSpec,
    trace: Trace | None = None,
    runner: Callable[..., RunRecord] | None = None,
    experiment: type = OrGateSharing,
    traces: Path | None = None,
) -> dict[str, Any]:
    """Run one emulation and return its results row: on the sim backend (with `trace` seeing
    every transmission), or on `runner` (a zenoh launcher's `run`). `experiment`: the class
    of the OR-gate experiment or of one derived from it (docs/extending.md). With `traces`
    (a folder) the run's trace is written there and the row names it (docs/traces.md)."""
    experiment = experiment(spec)
    record_it = traces is not None
    if runner is None:
        record = SimBackend(experiment, trace=trace, record=record_it).run()
    elif record_it:
        record = runner(experiment, record=True)
    else:
        record = runner(experiment)
    row = orgate_row(spec, record)
    if traces is not None and record.trace is not None:
        # A variant's values name it too, those that are not the default (20-ipkt-2-3-random)
        usual = RunSpec.make(spec.nodes, spec.scheme, spec.ipkts, programs=()).variant
        extra = [v for v, d in zip(spec.variant, usual, strict=True) if v != d]
        name = "-".join(map(str, (spec.nodes, spec.scheme, spec.ipkts, spec.run, *extra)))
        name += ".npz"
        hosts = ipkt_hosts(spec, RunSeeds(spec.run_seed, spec.nodes))
        meta = {
            "experiment": "orgate",
            "kinds": list(record.kinds),
            "ipkts_start": {str(i): h for i, h in enumerate(hosts)},  # iPkt -> its first host
        }
        row["trace"] = save_trace(traces / name, record, row, meta)
    return row


def check_plugins(p: Any) -> None:
    """Import the task and learner plugins `p` names and make one of each, here, before any
    run: a PluginError names one that fails (not a traceback from a worker)."""
    if p.task == "or-gate" and p.learner == "es":
        return
    spec = RunSpec.make(1, "bcast", params=p, programs=())
    try:
        exp = OrGateSharing(spec)
        exp.learner(np.random.default_rng(0), exp.task(), social=True)
    except plugins.PluginError:
        raise
    except Exception as exc:  # noqa: BLE001 - a plugin's own error, in one line
        which = f"task {p.task!r}" if p.task != "or-gate" else f"learner {p.learner!r}"
        raise plugins.PluginError(
            f"the {which} plugin fails: {type(exc).__name__}: {one_line(exc)}"
        ) from None


def plan(cfg: SweepConfig) -> list[RunSpec]:
    """Every run of the sweep, in the order rows are written. Plugins it names are imported
    here first, so one that fails stops the sweep before any run (core/plugins.py)."""
    variants = cfg.variant_params()
    programs = {p.policy: policy_programs(p.policy) for p in variants}
    for p in {(p.task, p.learner): p for p in variants}.values():
        check_plugins(p)
    specs, seen = [], set()
    for p in variants:  # a variant's runs share the run seeds of the others (paired runs)
        for n in cfg.nodes:
            for scheme in cfg.schemes:
                counts = resolve_ipkts(cfg.ipkts, n) if scheme == "ipkt" else (0,)
                for x in counts:
                    for r in range(cfg.runs):
                        spec = RunSpec.make(
                            n,
                            scheme,
                            x,
                            run=r,
                            seed=cfg.seed,
                            params=p,
                            programs=programs[p.policy],
                        )
                        if spec.key not in seen:  # b-cast's runs are one for every policy
                            seen.add(spec.key)
                            specs.append(spec)
    return specs


class _Run:
    """A picklable run function for workers and the zenoh launcher; `traces`: --trace's folder."""

    def __init__(self, traces: Path | None = None) -> None:
        self.traces = traces

    def __call__(
        self, spec: RunSpec, runner: Callable[..., RunRecord] | None = None
    ) -> tuple[dict, list]:
        return run_one(spec, runner=runner, traces=self.traces), []

    def probe(self, spec: RunSpec) -> None:
        probe_run(spec)


def probe_run(spec: RunSpec) -> None:
    """Build node 0 of `spec`'s run and no more: a Dask worker shows it can make the run
    (its task and learner plugins load: experiments/cluster.py `Probes`)."""
    OrGateSharing(spec).build_node(0, RunSeeds(spec.run_seed, spec.nodes), {})


def row_key(row: dict[str, Any]) -> tuple:
    """The run a row is of, as `RunSpec.key` names it (resume, merge and studies match them)."""
    return (row["nodes"], row["scheme"], row["ipkts"], row["run"], *variant(row))


def run_sweep(
    cfg: SweepConfig, out: Path, progress: Callable[[int, int], Any] | None = None
) -> list[dict[str, Any]]:
    """Run what is missing from `out` and return every row of the sweep (old and new)."""
    specs = plan(cfg)  # its plugins first: one that fails leaves no results folder
    open_results(out, to_toml_mapping(cfg), SHAPE_ONLY, to_toml_mapping(SweepConfig()))
    results = Results(out, REQUIRED, row_key)
    fn = _Run(out / "traces" if cfg.trace else None)
    if cfg.backend == "zenoh":
        rows, _ = execute(results, specs, zenoh_runs(fn, cfg.zenoh, cfg.watch), progress)
    else:
        rows, _ = execute(results, specs, (fn, cfg.jobs, parse_executor(cfg.executor)), progress)
    return rows
