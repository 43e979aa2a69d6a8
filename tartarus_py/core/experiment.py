"""What a backend needs to run a swarm, whatever the experiment (docs/architecture.md).

An *experiment* (the OR-gate sharers, learning robots, or one of a user's) is a factory of
node logic with a `Plan`: how many nodes, how long, on which network, on which clock. A
backend receives one and never imports it: the sim backend builds every node in its process,
a zenoh node process rebuilds the experiment from the spec the controller serves (it carries
the experiment's name and its parameters) and builds only its own node.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from tartarus_py.core.bounds import json_problem
from tartarus_py.core.clock import RunClock
from tartarus_py.core.node import NodeLogic
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.core.topology import Topology
from tartarus_py.core.wire import Wire

__all__ = ["ChecksResults", "Experiment", "Plan", "Spec", "build_topology", "result_problem"]


@dataclass(frozen=True)
class Plan:
    """The schedule of one run, as every backend reads it."""

    nodes: int
    iterations: int  # iteration cap per node
    run_seed: int  # fixes every random draw of the run (tartarus_py.core.seeds)
    max_degree: int
    rewire: str  # 'global' or 'per-node'
    rewire_fraction: float
    rewire_every: float  # iterations between topology epochs
    counting: str  # 'unicast' or 'radio'
    latency: float  # sim: message latency, iterations
    jitter: float  # an iteration lasts 1 +/- jitter
    period: float  # zenoh: wall-clock seconds per iteration
    stop_solved: int | None = None  # quiesce once this many nodes are solved (None: to the cap)
    label: str = "run"  # the stem of the run's id (letters, digits, '-')

    @property
    def clock(self) -> RunClock:
        """The run's epochs and cap (core/clock.py)."""
        return RunClock(self.rewire_every, self.iterations, self.jitter)


def build_topology(plan: Plan, seeds: RunSeeds) -> Topology:
    """The run's rewiring schedule, from its topology stream."""
    return Topology(
        plan.nodes,
        np.random.default_rng(seeds.topology),
        max_degree=plan.max_degree,
        rewire=plan.rewire,
        fraction=plan.rewire_fraction,
    )


class Spec(Protocol):
    """One run of a set, as sweeps, studies and results folders read it, whatever the
    experiment: `key` names it (a row of it has the same `row_key`), `nodes` is how many
    node processes it starts (a zenoh router's node accounts), `kind` its experiment's name,
    `cost` a rough relative cost (the long ones start first)."""

    @property
    def key(self) -> tuple: ...
    @property
    def nodes(self) -> int: ...
    @property
    def kind(self) -> str: ...
    @property
    def cost(self) -> float: ...


@runtime_checkable
class ChecksResults(Protocol):
    """An experiment that checks a node's reported `result` against its own schema before a
    row is built from it (a zenoh node may be compromised: docs/zenoh.md, "Frames and
    identities"). Any result is first checked to be bounded JSON (core/bounds.py)."""

    def check_result(self, node: int, result: dict[str, Any]) -> str | None:
        """Why node `node`'s `result` is not one this experiment's nodes make, or None."""
        ...


def result_problem(experiment: Any, node: int, result: dict[str, Any]) -> str | None:
    """Why a reported result may not reach a results row (bounds, then the experiment's own
    schema), or None."""
    problem = json_problem(result)
    if problem is None and isinstance(experiment, ChecksResults):
        problem = experiment.check_result(node, result)
    return problem


class Experiment(Protocol):
    """A node factory with its plan. `name` is how a zenoh spec names it: a registered name
    (`tartarus_py.experiments.EXPERIMENTS`) or an import path 'package.module:Class'."""

    name: ClassVar[str]
    wire: ClassVar[Wire]
    plan: Plan

    def encode(self) -> bytes:
        """Every parameter of the run, encoded (msgpack) for the zenoh control plane."""
        ...

    @classmethod
    def decode(cls, data: bytes) -> Experiment:
        """The experiment back from `encode()`'s bytes; raises ValueError if they are not one."""
        ...

    def build_node(self, i: int, seeds: RunSeeds, local: Mapping[str, Any]) -> NodeLogic:
        """Node i's logic. `local`: what only the process running it knows (a robot's body
        and device); {} means the experiment's defaults."""
        ...
