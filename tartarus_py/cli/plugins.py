"""`tartarus plugins`: the plugins installed here by group, without importing them; with
`--check`, each imported and tried as a run would, and each policy's digest with the line
its author pins it with (docs/extending.md, "A plugin package")."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from tartarus_py.core import plugins

__all__ = ["add_parser"]


def add_parser(sub: Any) -> None:
    cmd = sub.add_parser(
        "plugins",
        help="list the plugins installed here (policies, tasks, learners, bodies); --check",
        description="List the plugins installed here, by entry-point group, without importing "
        "them. With --check, import each and try it as a run would: a policy's program is "
        "compiled and its pinned digest compared (its sha256 and the pin line are printed), a "
        "task and a learner are built once, a body must be callable. Exit status 2 when one "
        "fails.",
    )
    cmd.add_argument("--check", action="store_true", help="import and try every plugin")
    cmd.set_defaults(func=run)


def _policy(name: str) -> str:
    from tartarus_py.ipm.registry import PROGRAM_PARTS, digest, policy_source

    if name in PROGRAM_PARTS:  # a run takes the built-in program of that name, never this
        raise plugins.PluginError(f"policy plugin {name!r} is shadowed by the built-in program")
    source = policy_source(name)  # compiled, and its pin checked: PluginError if not
    assert source is not None
    obj = plugins.load("policies", name)
    pinned = None if isinstance(obj, str) else getattr(obj, "sha256", None)
    line = f'sha256 = "{digest(source)}"'
    return f"ok, pinned: {line}" if pinned else f"ok, not pinned; to pin it: {line}"


def _built(kind: str, name: str) -> str:
    from tartarus_py.config import RunParams
    from tartarus_py.experiments.orgate.runs import check_plugins

    field = {"tasks": "task", "learners": "learner"}[kind]
    check_plugins(dataclasses.replace(RunParams(), **{field: name}))
    return "ok, built"


def _check(kind: str, name: str) -> str:
    if kind == "policies":
        return _policy(name)
    if kind in ("tasks", "learners"):
        return _built(kind, name)
    if not callable(plugins.load(kind, name)):
        raise plugins.PluginError(f"body plugin {name!r} is not callable")
    return "ok, callable"


def run(args: argparse.Namespace) -> int:
    failed = 0
    for kind, group in plugins.GROUPS.items():
        found = plugins.installed(kind)
        print(f"{group}: {len(found)} installed" + (":" if found else ""))
        width = max((len(n) for n in found), default=0)
        for name, value in found.items():
            line = f"  {name:<{width}}  {value}"
            if args.check:
                try:
                    line += f"  {_check(kind, name)}"
                except plugins.PluginError as exc:
                    failed += 1
                    line += f"  FAILED: {exc}"
            print(line)
    if failed:
        print(f"tartarus plugins: {failed} failed", flush=True)
    return 2 if failed else 0
