"""The experiments built on the core (docs/architecture.md, "Experiments").

An experiment is a node factory with its plan (`tartarus_py.core.experiment.Experiment`):
`orgate` (nodes learn the OR gate and share by broadcast or iPkts: `tartarus emulate`) and
`robots` (learning robots in the arena or on NXT bodies: `tartarus learn`). A zenoh spec names
its experiment; `resolve` turns the name back into the class in any node process: a
registered name, or an import path 'package.module:Class' for an experiment of your own
(docs/extending.md).
"""

from __future__ import annotations

import importlib
from typing import Any

from tartarus_py.core.errors import UserError

__all__ = ["EXPERIMENTS", "UnknownExperiment", "experiment_class", "register", "resolve"]

EXPERIMENTS: dict[str, str] = {
    "orgate": "tartarus_py.experiments.orgate.experiment:OrGateSharing",
    "robots": "tartarus_py.experiments.robots.experiment:LearningRobots",
}


class UnknownExperiment(UserError):
    """A spec names an experiment this installation does not have."""


def register(cls: type) -> type:
    """Register an experiment class under its `name` (usable as a decorator)."""
    EXPERIMENTS[cls.name] = f"{cls.__module__}:{cls.__qualname__}"
    return cls


def experiment_class(name: str) -> Any:
    """The experiment class a spec names: registered, or 'package.module:Class'."""
    path = EXPERIMENTS.get(name, name)
    module, _, attr = path.partition(":")
    if not attr:
        raise UnknownExperiment(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})")
    try:
        cls = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError):
        raise UnknownExperiment(f"experiment {name!r} is not installed here") from None
    if not (hasattr(cls, "decode") and hasattr(cls, "build_node") and hasattr(cls, "wire")):
        raise UnknownExperiment(f"{name!r} is not an experiment")
    return cls


def resolve(name: str, data: bytes) -> Any:
    """The experiment of a zenoh spec: its class's `decode(data)`. Raises UnknownExperiment,
    or ValueError for parameters that are not the experiment's."""
    return experiment_class(name).decode(data)
