"""The tree shows the architecture (docs/architecture.md): what installs, and what imports what."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setuptools() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_package_folder_installs_beneath_the_one_namespace():
    st = _setuptools()
    folders = {name: ROOT / path for name, path in st["package-dir"].items()}
    found = set()
    for name, base in folders.items():
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            found.add(".".join((name, *rel.parts)))
    listed = set(st["packages"])
    assert found == listed, f"packages missing from pyproject: {sorted(found - listed)}"
    assert all(p == "tartarus_py" or p.startswith("tartarus_py.") for p in listed)
