"""Trusted iPkt programs: their sources, digests, and a host-side compile-once cache.

DESIGN.md §7 (Trust): a host runs an iPkt's code only if the SHA-256 of the source it carries is
in the host's trusted registry. The code really travels with the packet; the registry is the
list of digests a host accepts, and compiled code is cached per digest.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from importlib import resources
from types import SimpleNamespace
from typing import Any

from tartarus_py.ipm.ipkt import Program

__all__ = ["PROGRAM_PARTS", "ProgramRegistry", "Untrusted", "digest"]

VERSION = "1"

# Program name (the --policy value) -> source files, concatenated in order.
PROGRAM_PARTS: dict[str, tuple[str, ...]] = {
    "conscientious": ("common.py", "conscientious.py"),
    "least-recent": ("common.py", "least_recent.py"),
    "random": ("common.py", "random_walk.py"),
    "fitness-triggered": ("common.py", "conscientious.py", "fitness_trigger.py"),
}


class Untrusted(Exception):
    """An iPkt's program is not in the trusted registry, or its digest does not match."""


def digest(source: str) -> str:
    return hashlib.sha256(source.encode()).hexdigest()


@functools.cache
def _source(name: str) -> str:
    files = resources.files("tartarus_py.ipm.programs")
    return "\n".join(files.joinpath(part).read_text() for part in PROGRAM_PARTS[name])


@dataclass
class ProgramRegistry:
    """Digests a host trusts, and the programs it has compiled (once per digest)."""

    trusted: dict[str, str]  # digest -> program name
    _programs: dict[str, Program]
    _compiled: dict[str, SimpleNamespace] = field(default_factory=dict)

    @classmethod
    def builtin(cls) -> ProgramRegistry:
        programs = {}
        for name in PROGRAM_PARTS:
            src = _source(name)
            programs[name] = Program(name=name, version=VERSION, source=src, sha256=digest(src))
        trusted = {p.sha256: p.name for p in programs.values()}
        return cls(trusted=trusted, _programs=programs)

    def program(self, name: str) -> Program:
        """The program a new iPkt of this policy carries."""
        return self._programs[name]

    def load(self, program: Program) -> Any:
        """Verify the code an arriving iPkt carries and compile it once per digest; or Untrusted."""
        if program.sha256 not in self.trusted:
            raise Untrusted(f"program {program.name!r} has an untrusted digest")
        if digest(program.source) != program.sha256:
            raise Untrusted(f"program {program.name!r} does not match its digest")
        code = self._compiled.get(program.sha256)
        if code is None:
            namespace: dict[str, Any] = {}
            exec(compile(program.source, f"<ipkt program {program.name}>", "exec"), namespace)
            code = SimpleNamespace(**{k: namespace[k] for k in ("exchange", "ready", "choose")})
            self._compiled[program.sha256] = code
        return code
