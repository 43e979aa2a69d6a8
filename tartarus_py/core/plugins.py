"""Plugins: iPkt programs, tasks, learners and bodies found through entry points
(docs/extending.md, "A plugin package").

A package declares them in its pyproject under the groups of `GROUPS`; a name becomes a
choice of --policy, --task, --learner or --body wherever the package is installed. Names are
listed without importing anything; a plugin is imported only when a run asks for it, and one
that fails to import, or is not what its group needs, is a `PluginError` naming it in one
line. Only iPkt programs travel: their source and digest go in the controller's signed spec,
so a node runs the programs its run lists, whatever is installed where it runs. A task, a
learner or a body is code a node runs itself: it must be installed where the node runs.
"""

from __future__ import annotations

import functools
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from tartarus_py.core.errors import UserError, one_line

__all__ = ["GROUPS", "PluginError", "installed", "load", "names"]

GROUPS = {
    "policies": "tartarus.policies",  # an iPkt program: its source (str), or an object with
    # `source` and optionally `sha256`, the digest its author pinned
    "tasks": "tartarus.tasks",  # task(params) -> a task (evaluate, n_weights, max_fitness)
    "learners": "tartarus.learners",  # learner(rng, task, *, social, params) -> a learner
    "bodies": "tartarus.bodies",  # body(local, arena) -> a body (scenarios/body.py)
}


_ONE = {"policies": "policy", "tasks": "task", "learners": "learner", "bodies": "body"}


class PluginError(UserError):
    """A plugin that cannot be used (one line naming it)."""


@functools.cache  # what is installed does not change while a process runs
def _points(kind: str) -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUPS[kind])}


def names(kind: str) -> tuple[str, ...]:
    """The plugins of `kind` installed here, by name (nothing is imported)."""
    return tuple(sorted(_points(kind)))


def installed(kind: str) -> dict[str, str]:
    """{name: what its entry point names (`module:attribute`)} of `kind`, nothing imported."""
    return {name: ep.value for name, ep in sorted(_points(kind).items())}


def load(kind: str, name: str) -> Any:
    """The object plugin `name` of `kind` names; PluginError if it is not installed or its
    module does not import."""
    ep = _points(kind).get(name)
    if ep is None:
        raise PluginError(f"no {_ONE[kind]} plugin {name!r} is installed here")
    try:
        return ep.load()
    except (Exception, SystemExit) as exc:  # noqa: BLE001 - whatever its import raised
        detail = one_line(exc)
        raise PluginError(
            f"plugin {name!r} ({GROUPS[kind]}: {ep.value}) failed to import: "
            f"{type(exc).__name__}: {detail}"
        ) from None
