"""What both experiments share: their spec on the wire, their trusted programs, their plan.

An experiment's parameters travel in the zenoh spec as msgpack of its spec dataclass (a
`RunSpec` or a `LearnSpec`); decoding validates every field, as the command line does. A spec
carries the source and SHA-256 of every migration policy that is not built in (registered
in the controller's process or a plugin installed there), signed by the controller
(docs/extending.md): a node process trusts exactly those, whatever is installed where it
runs, so they are registered before the parameters that name them are checked.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any, ClassVar

import msgspec

from tartarus_py.core.experiment import Plan
from tartarus_py.ipm.registry import ProgramRegistry, digest, policy_source, register_policy

__all__ = ["SpecExperiment", "make_plan", "policy_programs"]


class _Programs(msgspec.Struct):
    """The one field of a spec read before the others (unknown fields ignored)."""

    programs: list[tuple[str, str, str]] = []


def policy_programs(policy: str) -> tuple[tuple[str, str, str], ...]:
    """What a run's spec must carry of `policy`: (name, source, sha256), if not built in."""
    source = policy_source(policy)
    return ((policy, source, digest(source)),) if source is not None else ()


def make_plan(p: Any, *, nodes: int, run_seed: int, label: str, stop_solved: int | None) -> Plan:
    """The plan of a run from its parameters (`RunParams` or `LearnParams`: the same names)."""
    return Plan(
        nodes=nodes,
        iterations=p.iterations,
        run_seed=run_seed,
        max_degree=p.max_degree,
        rewire=p.rewire,
        rewire_fraction=p.rewire_fraction,
        rewire_every=p.rewire_every,
        counting=p.counting,
        latency=p.latency,
        jitter=p.jitter,
        period=p.period,
        stop_solved=stop_solved,
        label=label,
    )


class SpecExperiment:
    """An experiment whose parameters are one spec dataclass, `spec_type`, held as `run_spec`."""

    spec_type: ClassVar[type]

    def __init__(self, spec: Any) -> None:
        self.run_spec = spec

    def encode(self) -> bytes:
        return msgspec.msgpack.encode(self.run_spec)

    @classmethod
    def decode(cls, data: bytes) -> Any:
        try:
            for name, source, sha in msgspec.msgpack.decode(data, type=_Programs).programs:
                if digest(source) != sha:
                    raise ValueError(f"program {name!r} does not match its digest")
                register_policy(name, source)  # signed by the controller: trusted here
            return cls(msgspec.msgpack.decode(data, type=cls.spec_type))
        except (msgspec.DecodeError, msgspec.ValidationError, ValueError) as exc:
            raise ValueError(f"not a spec of experiment {cls.name!r}: {exc}") from None

    @cached_property
    def registry(self) -> ProgramRegistry:
        """The iPkt programs a node of this run trusts: built-in, and the spec's."""
        return ProgramRegistry.builtin({name: src for name, src, _ in self.run_spec.programs})
