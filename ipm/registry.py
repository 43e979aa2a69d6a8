"""Trusted iPkt programs: their sources, digests, and a host-side compile-once cache.

A host runs an iPkt's code only if the SHA-256 of the source it carries is in the host's
trusted registry (docs/architecture.md, "iPkts"). The code really travels with the packet; the
registry is the list of digests a host accepts, and compiled code is cached per digest.
Trusted are the built-in programs and those a user registers (`register_policy`); a run's
spec carries the source of every non-built-in policy it uses, signed by its controller, so
node processes elsewhere trust exactly those (docs/extending.md). The source travels in every
migration, comments included, so its bytes are part of every run's byte and energy counts:
editing a program's comments changes those figures (they cite docs/architecture.md, "iPkts",
in as few bytes as they did before).
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from importlib import resources
from types import SimpleNamespace
from typing import Any

from tartarus_py.core import plugins
from tartarus_py.core import policies as policy_names
from tartarus_py.core.errors import TartarusError
from tartarus_py.ipm.ipkt import Program

__all__ = [
    "PROGRAM_PARTS",
    "ProgramRegistry",
    "Untrusted",
    "digest",
    "policies",
    "policy_source",
    "register_policy",
]

VERSION = "1"
_FUNCTIONS = ("exchange", "ready", "choose")

# Program name (the --policy value) -> source files, concatenated in order.
PROGRAM_PARTS: dict[str, tuple[str, ...]] = {
    "conscientious": ("common.py", "conscientious.py"),
    "least-recent": ("common.py", "least_recent.py"),
    "random": ("common.py", "random_walk.py"),
    "fitness-triggered": ("common.py", "conscientious.py", "fitness_trigger.py"),
}


class Untrusted(TartarusError):
    """An iPkt's program is not in the trusted registry, or its digest does not match."""


def digest(source: str) -> str:
    return hashlib.sha256(source.encode()).hexdigest()


_USER: dict[str, str] = {}  # policies registered in this process: name -> source


@functools.cache
def _source(name: str) -> str:
    files = resources.files("tartarus_py.ipm.programs")
    return "\n".join(files.joinpath(part).read_text() for part in PROGRAM_PARTS[name])


def _compile(name: str, source: str) -> SimpleNamespace:
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<ipkt program {name}>", "exec"), namespace)
    missing = [f for f in _FUNCTIONS if not callable(namespace.get(f))]
    if missing:
        raise ValueError(f"iPkt program {name!r} does not define {', '.join(missing)}")
    return SimpleNamespace(**{k: namespace[k] for k in _FUNCTIONS})


def register_policy(name: str, source: str) -> None:
    """Trust a migration program of your own in this process, as policy `name` (its source
    defines `exchange`, `ready` and `choose`, like the files of ipm/programs/)."""
    if not name or len(name) > 64 or name in PROGRAM_PARTS:
        raise ValueError(f"policy name {name!r} is empty, too long or built in")
    _compile(name, source)  # fails now, not in the middle of a run
    _USER[name] = source
    policy_names.registered(name)  # a --policy choice now (core/policies.py)


def policies() -> tuple[str, ...]:
    """Every policy a run may use here (core/policies.py `names`)."""
    return policy_names.names()


def policy_source(name: str) -> str | None:
    """The source of a registered or plugin (non-built-in) policy, None for a built-in one.
    A plugin's program that does not compile, or whose source does not match the digest its
    plugin pinned, is a PluginError naming it."""
    if name in PROGRAM_PARTS:
        return None
    if name in _USER:
        return _USER[name]
    obj = plugins.load("policies", name)
    source = obj if isinstance(obj, str) else getattr(obj, "source", None)
    if not isinstance(source, str):
        raise plugins.PluginError(f"policy plugin {name!r} gives no program source")
    pinned = None if isinstance(obj, str) else getattr(obj, "sha256", None)
    if pinned is not None and pinned != digest(source):
        raise plugins.PluginError(
            f"iPkt program {name!r}: its source does not match the digest its plugin pinned "
            f"(pinned {str(pinned)[:64]!r}, the source's sha256 is {digest(source)!r}; "
            f'once you have reviewed this source, pin sha256 = "{digest(source)}")'
        )
    try:
        register_policy(name, source)  # compiled now, and trusted in this process
    except Exception as exc:  # noqa: BLE001 - a program that does not load: one line
        raise plugins.PluginError(f"iPkt program {name!r} does not load: {exc}") from None
    return source


@dataclass
class ProgramRegistry:
    """Digests a host trusts, and the programs it has compiled (once per digest)."""

    trusted: dict[str, str]  # digest -> program name
    _programs: dict[str, Program]
    _compiled: dict[str, SimpleNamespace] = field(default_factory=dict)

    @classmethod
    def builtin(cls, extra: dict[str, str] | None = None) -> ProgramRegistry:
        """The built-in programs, and `extra` ({name: source}: a run's user policies)."""
        programs = {}
        for name in PROGRAM_PARTS:
            src = _source(name)
            programs[name] = Program(name=name, version=VERSION, source=src, sha256=digest(src))
        for name, src in (extra or {}).items():
            programs[name] = Program(name=name, version="user", source=src, sha256=digest(src))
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
            try:
                code = _compile(program.name, program.source)
            except Exception as exc:  # a trusted program that does not compile is refused
                raise Untrusted(f"program {program.name!r} does not load: {exc}") from None
            self._compiled[program.sha256] = code
        return code
