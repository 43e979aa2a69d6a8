"""Parameters of the OR-gate sharing emulation (`tartarus emulate`): one run, and the sweep.

`RunParams` holds what one run depends on (every runs.jsonl row carries them); `SweepConfig`
adds what chooses the set of runs (sizes, schemes, iPkt counts, repetitions) and the backend.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field

from tartarus_py.config.common import RunsConfig, SharingParams, counting_param, policy_param
from tartarus_py.config.executor import check_executor
from tartarus_py.config.fields import PERIOD_MAX_S, ConfigError, check_fields, param
from tartarus_py.config.zenoh import ZenohSettings, check_packing, check_watch
from tartarus_py.core import plugins

__all__ = ["AXES", "SCHEMES", "RunParams", "SweepConfig", "parse_ipkts", "resolve_ipkts"]

SCHEMES = ("bcast", "ipkt", "none")
"""Sharing schemes: broadcast, iPkts, and `none`, the no-sharing control (encapsulated learning,
no message at all; docs/interpretations.md, "Lineage and the no-sharing control")."""
DEFAULT_SCHEMES = ("bcast", "ipkt")  # the default sweep (README's table) compares these two


@dataclass(frozen=True)
class RunParams(SharingParams):
    """Parameters of one emulation run; every runs.jsonl row carries them (docs/results.md)."""

    iterations: int = param(2000, "iteration cap per node", lo=1, hi=10_000_000)
    until: str = param(
        "converged",
        "end a run when 90%% of nodes hold a solution ('converged') "
        "or only at the iteration cap ('cap')",
        choices=("converged", "cap"),
    )
    counting: str = counting_param(axis=True)  # swept: declared again, in its place
    policy: str = policy_param(axis=True)
    task: str = param(
        "or-gate",
        "what nodes learn: 'or-gate', or a task plugin's name (docs/extending.md)",
        choices=lambda: ("or-gate", *plugins.names("tasks")),
        axis=True,
    )
    learner: str = param(
        "es",
        "each node's learner: 'es', the (1+1)-online ES, or a learner plugin's name",
        choices=lambda: ("es", *plugins.names("learners")),
        axis=True,
    )
    tolerance: float = param(
        0.1, "OR gate solved when every |output - target| < tolerance", lo=0, hi=1, lo_open=True
    )
    solved_share: float = param(
        0.9, "share of nodes that must hold a solution for t90", lo=0, hi=1, lo_open=True
    )
    p_social: float = param(
        0.3, "bcast: probability of a social step (challenger from the inbox)", lo=0, hi=1
    )
    share_threshold: float = param(
        0.3, "bcast: send the champion when fitness/max exceeds this", lo=0, hi=1
    )
    inbox_size: int = param(20, "bcast: controllers kept in the inbox", lo=1, hi=100_000)
    trigger_fitness: float = param(
        0.9, "fitness-triggered policy: move once the carried fitness/max reaches this", lo=0, hi=1
    )
    max_dwell: int = param(
        10,
        "fitness-triggered policy: move anyway after this many host iterations",
        lo=1,
        hi=1_000_000,
    )
    # 0.1 s is the paper's 10 Hz control loop; at 0.05 s delivery through two processes and the
    # router is a tenth of an iteration and slows broadcast spreading measurably (docs).
    period: float = param(
        0.1, "zenoh backend: wall-clock seconds per iteration", lo=0.001, hi=PERIOD_MAX_S
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if self.sigma_min > self.sigma_max:
            raise ConfigError(f"sigma-min ({self.sigma_min}) exceeds sigma-max ({self.sigma_max})")


@dataclass(frozen=True)
class SweepConfig(RunsConfig):
    """Which runs `tartarus emulate` makes, and where their results go."""

    nodes: tuple[int, ...] = param(
        (20, 40, 80), "network sizes N, comma-separated", lo=1, hi=1_000_000
    )
    schemes: tuple[str, ...] = param(
        DEFAULT_SCHEMES,
        "sharing schemes, comma-separated ('none': the no-sharing control)",
        choices=SCHEMES,
    )
    ipkts: tuple[str, ...] = param(
        ("5%", "10%", "20%"),
        "iPkt counts for the ipkt scheme: numbers "
        "or percentages of N (at least 1), comma-separated",
    )
    runs: int = param(10, "runs per (N, scheme, iPkts) cell", lo=1, hi=1_000_000)
    seed: int = param(
        0,
        "sweep seed; run r of size N uses the same derived seed for every scheme",
        lo=0,
        hi=2**63 - 1,
    )
    backend: str = param(
        "sim",
        "'sim': embedded discrete-event backend (simpy, deterministic); "
        "'zenoh': one OS process per node over Eclipse Zenoh",
        choices=("sim", "zenoh"),
    )
    params: RunParams = field(default_factory=RunParams, metadata={"help": ""})
    zenoh: ZenohSettings = field(default_factory=ZenohSettings, metadata={"help": ""})
    # The run parameters swept like --nodes (`--policy a,b`): (name, values), each of AXES
    # at most once, in AXES' order; `params` holds every axis' first value.
    variants: tuple[tuple[str, tuple[str, ...]], ...] = field(default=(), metadata={})

    def __post_init__(self) -> None:
        check_fields(self)
        self._check_variants()
        check_executor(self.executor, self.backend, self.trace)
        check_packing(self.zenoh, self.backend, tuple(self.nodes), "--nodes")
        check_watch(self.watch, self.backend)
        for spec in self.ipkts:
            parse_ipkts(spec)
        if not self.nodes or not self.schemes:
            raise ConfigError("--nodes and --schemes need at least one value")
        if "ipkt" in self.schemes:
            if not self.ipkts:
                raise ConfigError("--ipkts needs at least one value with the ipkt scheme")
            for n in self.nodes:
                resolve_ipkts(self.ipkts, n)

    def _check_variants(self) -> None:
        names = [name for name, _ in self.variants]
        if names != [a for a in AXES if a in names]:
            raise ConfigError(f"variants: {names} are not distinct names of {', '.join(AXES)}")
        for name, values in self.variants:
            flag = "--" + name
            if len(values) < 2 or len(set(values)) != len(values):
                raise ConfigError(f"{flag}: a variant axis needs distinct values, got {values}")
            if values[0] != getattr(self.params, name):
                raise ConfigError(f"{flag}: params.{name} must be the first of {values}")
            for v in values[1:]:
                dataclasses.replace(self.params, **{name: v})  # each value checked as one

    def variant_params(self) -> list[RunParams]:
        """The run parameters of each variant: every combination of the axes' values, the
        first axis slowest; [params] when nothing is swept."""
        names = [name for name, _ in self.variants]
        combos = itertools.product(*(values for _, values in self.variants))
        return [
            dataclasses.replace(self.params, **dict(zip(names, c, strict=True))) for c in combos
        ]


AXES = tuple(f.name for f in dataclasses.fields(RunParams) if f.metadata.get("axis"))
"""Run parameters a sweep may take several values of, each run made under each (--policy,
--counting, --task, --learner); every row carries its value, and summaries split by it."""


def parse_ipkts(spec: str) -> tuple[str, float]:
    """'5%' -> ('pct', 5.0); '3' -> ('count', 3.0). Raises ConfigError on anything else."""
    s = str(spec).strip()
    try:
        value = float(s[:-1]) if s.endswith("%") else int(s)
    except ValueError:
        raise ConfigError(f"--ipkts: {s!r} is not a count or a percentage like 10%") from None
    if s.endswith("%"):
        if not (math.isfinite(value) and 0 < value <= 100):
            raise ConfigError(f"--ipkts: {s!r} must be a percentage in (0%, 100%]")
        return ("pct", value)
    count = value
    if count < 1:
        raise ConfigError(f"--ipkts: {s!r} must be at least 1")
    return ("count", float(count))


def resolve_ipkts(specs: tuple[str, ...], n: int) -> tuple[int, ...]:
    """The distinct iPkt counts the specs give at size N (x ∝ N, at least 1)."""
    counts: list[int] = []
    for spec in specs:
        kind, value = parse_ipkts(spec)
        x = max(1, round(value * n / 100)) if kind == "pct" else int(value)
        if x > n:
            raise ConfigError(
                f"--ipkts: {spec} gives {x} iPkts for {n} nodes (at most one per node)"
            )
        if x not in counts:
            counts.append(x)
    return tuple(counts)
