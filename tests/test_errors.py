"""core/errors.py: one error family. Every exception class of the package derives from
`TartarusError` (SIGTERM's `Terminated`, a KeyboardInterrupt, aside); those the command line
prints as one line and exit status 2 derive from `UserError`."""

import ast
import importlib
from pathlib import Path

import pytest

from tartarus_py.core.errors import TartarusError, UserError, one_line

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("tartarus_py", "agents", "ipm", "scenarios", "analysis")  # all install as tartarus_py.*
USER = {"ConfigError", "PluginError", "ResultsError", "TraceError", "ReplayError"}
USER |= {"UnknownExperiment", "ZenohError", "UserError"}


def _exception_classes():
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(path.read_text())
            rel = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            module = ".".join(
                ["tartarus_py", *parts]
                if folder == "tartarus_py"
                else ["tartarus_py", folder, *parts]
            )
            for node in tree.body:
                if isinstance(node, ast.ClassDef) and node.bases:
                    cls = getattr(importlib.import_module(module), node.name)
                    if isinstance(cls, type) and issubclass(cls, BaseException):
                        yield module, cls


def test_every_exception_is_of_the_family_and_the_users_ones_are_user_errors():
    found = {cls.__name__: cls for _, cls in _exception_classes()}
    assert USER <= set(found)
    for name, cls in found.items():
        if name == "Terminated":
            assert issubclass(cls, KeyboardInterrupt)
            continue
        assert issubclass(cls, TartarusError), name
        assert issubclass(cls, UserError) == (name in USER), name


def test_the_check_sees_a_stray_exception():
    class Stray(ValueError):
        pass

    assert not issubclass(Stray, TartarusError)


@pytest.mark.parametrize(
    "exc, line",
    [
        (ValueError("first\nsecond"), "first"),
        (RuntimeError(""), "RuntimeError"),
        (
            FileNotFoundError(2, "No such file or directory", "x.toml"),
            "No such file or directory: x.toml",
        ),
        (OSError(13, "Permission denied"), "Permission denied"),
    ],
)
def test_one_line(exc, line):
    assert one_line(exc) == line
