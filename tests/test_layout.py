"""The tree shows the architecture (docs/architecture.md): what installs, and what imports what."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import networkx as nx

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


# --- the layers (docs/architecture.md, "Layers") --------------------------------------------

FOLDERS = {"tartarus_py": "tartarus_py", "agents": "agents", "ipm": "ipm"}
FOLDERS |= {"scenarios": "scenarios", "analysis": "analysis"}
SUBPACKAGES = ("core", "results", "backends", "experiments", "study", "config", "cli")
# What the sans-I/O core must never import: no event loop, no network, no processes, no files.
NOT_IN_CORE = {
    "simpy",
    "zenoh",
    "multiprocessing",
    "subprocess",
    "socket",
    "select",
    "signal",
    "threading",
    "os",
    "io",
    "pathlib",
    "shutil",
    "tempfile",
    "tomllib",
    "json",
}


def _modules():
    """(layer, path, tree) of every module: the card's folders, tartarus_py's subpackages,
    and tartarus_py's own modules as 'front' (the API and __main__)."""
    for top, folder in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT / folder).parts
            if top != "tartarus_py":
                layer = top
            elif rel[0] in SUBPACKAGES:
                layer = rel[0]
            elif rel[0] == "_version.py":
                layer = "version"
            else:
                layer = "front"
            yield layer, path, ast.parse(path.read_text())


def _imports(tree):
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            yield from (a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
            yield n.module


def _layer_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "tartarus_py":
        return None
    if len(parts) == 1:
        return "front"
    if parts[1] in (*SUBPACKAGES, *FOLDERS):
        return parts[1]
    return "version" if parts[1] == "_version" else "front"


def _graph():
    g = nx.DiGraph()
    for layer, path, tree in _modules():
        g.add_node(layer)
        for mod in _imports(tree):
            other = _layer_of(mod)
            if other is not None and other != layer:
                g.add_edge(layer, other, where=str(path.relative_to(ROOT)))
    return g


def test_the_core_does_no_io_and_imports_only_the_core():
    for layer, path, tree in _modules():
        if layer != "core":
            continue
        for mod in _imports(tree):
            top = mod.split(".")[0]
            assert top not in NOT_IN_CORE, f"{path.name} imports {mod}"
            assert _layer_of(mod) in (None, "core"), f"{path.name} imports {mod}"
        calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
        assert not any(isinstance(c.func, ast.Name) and c.func.id == "open" for c in calls), path


def test_the_layers_import_each_other_without_a_cycle():
    g = _graph()
    cycles = list(nx.simple_cycles(g))
    assert not cycles, [
        [g.edges[a, b]["where"] for a, b in nx.utils.pairwise(c + c[:1])] for c in cycles
    ]
    # Backends run experiments they are handed and import none; learners, iPkts and bodies
    # know no backend, no experiment, no front door.
    assert not any(g.has_edge("backends", x) for x in ("experiments", "cli", "front"))
    for lower in ("agents", "ipm", "scenarios"):
        assert set(g.successors(lower)) <= {"core", "agents"}, (lower, list(g.successors(lower)))
    assert set(g.successors("analysis")) <= {"core", "agents", "results"}


def test_the_runtime_writes_through_the_results_layer_not_the_analysis():
    """The results layer (store, trace files, metrics, variants) imports only the core. What
    runs experiments reaches the analysis readers use only to draw its outputs: an
    experiment's writers (outputs.py) and the live page a launcher serves."""
    g = _graph()
    assert set(g.successors("results")) <= {"core"}, list(g.successors("results"))
    drawing = {"outputs.py", "livepage.py"}
    for layer, path, tree in _modules():
        if layer in ("backends", "experiments") and path.name not in drawing:
            bad = [m for m in _imports(tree) if _layer_of(m) == "analysis"]
            assert not bad, (str(path.relative_to(ROOT)), bad)


def test_config_stands_below_what_it_configures():
    """Parameters are read before anything runs: config imports the core (the policies'
    names included, core/policies.py), and no backend, experiment, analysis, study, iPkt
    or front door. One arrow stays: scenarios, for the NXT sensor map --nxt-sensors is
    parsed with."""
    g = _graph()
    assert set(g.successors("config")) <= {"core", "scenarios"}, [
        (x, g.edges["config", x]["where"]) for x in g.successors("config")
    ]


def test_the_cycle_check_sees_a_cycle():
    g = nx.DiGraph([("core", "experiments"), ("experiments", "core")])
    assert list(nx.simple_cycles(g))


def test_no_module_is_longer_than_about_four_hundred_lines():
    long = {
        str(path.relative_to(ROOT)): n
        for _, path, _ in _modules()
        if (n := len(path.read_text().splitlines())) > 430
    }
    assert not long, long
