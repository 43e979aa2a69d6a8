"""The names of the iPkt migration policies a run may use here, without their code: what
`--policy` may be (config reads it) while their programs and trust stay in ipm/registry.py."""

from __future__ import annotations

from tartarus_py.core import plugins

__all__ = ["BUILT_IN", "names", "registered"]

BUILT_IN = ("conscientious", "least-recent", "random", "fitness-triggered")
"""The programs shipped in ipm/programs/ (ipm/registry.py `PROGRAM_PARTS`, in this order)."""

_REGISTERED: list[str] = []  # names ipm.registry.register_policy trusted in this process


def registered(name: str) -> None:
    """A policy registered in this process (`register_policy` says so here)."""
    if name not in _REGISTERED:
        _REGISTERED.append(name)


def names() -> tuple[str, ...]:
    """Every policy a run may use here: the built-in ones, the registered ones, then the
    plugins installed (entry points `tartarus.policies`, core/plugins.py)."""
    extra = tuple(p for p in plugins.names("policies") if p not in _REGISTERED)
    return (*BUILT_IN, *_REGISTERED, *extra)
