"""The iPkt: a mobile code object carrying its program, a controller payload and where it has been.

These are msgspec schemas (docs/architecture.md, "iPkts"): a packet from the network is decoded
into them and validated field by field; nothing else is accepted.
"""

from __future__ import annotations

import math
from typing import Annotated

import msgspec

__all__ = ["IPkt", "Payload", "Program", "Weights"]

_Float = Annotated[float, msgspec.Meta(ge=-1e6, le=1e6)]
Weights = Annotated[list[_Float], msgspec.Meta(min_length=1, max_length=4096)]


class Program(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """The code an iPkt runs at each host: its name, version, Python source and SHA-256."""

    name: Annotated[str, msgspec.Meta(max_length=64)]
    version: Annotated[str, msgspec.Meta(max_length=32)]
    source: Annotated[str, msgspec.Meta(max_length=65536)]
    sha256: Annotated[str, msgspec.Meta(pattern="^[0-9a-f]{64}$")]


class Payload(msgspec.Struct, frozen=True, forbid_unknown_fields=True, omit_defaults=True):
    """A controller: flat ANN weights and the fitness its owner measured for them; for an
    antibody (immune learner) also its paratope, and `fitness` is its concentration C."""

    weights: Weights
    fitness: _Float
    paratope: Annotated[
        list[Annotated[float, msgspec.Meta(ge=0.0, le=1.0)]], msgspec.Meta(max_length=16)
    ] = []

    def __post_init__(self) -> None:
        # msgspec's range checks let NaN through; a NaN fitness would win or lose every comparison.
        # One C-level sum finds a NaN or an infinity anywhere in the weights (both propagate);
        # the schema bounds every weight to 1e6, so a sum of finite weights cannot overflow.
        # A per-element check cost ~3 us per 2 KB message, most of a frame's decoding time.
        if (
            not math.isfinite(self.fitness)
            or not math.isfinite(sum(self.weights))
            or not math.isfinite(sum(self.paratope))
        ):
            raise ValueError("payload holds a non-finite number")


class IPkt(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One intelligent packet. `visited` lists every host in order, the first one included."""

    id: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    program: Program
    payload: Payload
    visited: Annotated[
        list[Annotated[int, msgspec.Meta(ge=0, le=2**31)]],
        msgspec.Meta(min_length=1, max_length=1_000_000),
    ]
    hops: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    born: _Float
