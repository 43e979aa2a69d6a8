"""Plugins (core/plugins.py): the example plugin package of examples/, installed for real and
run from the command line on both backends; plugins that fail are one line naming them."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import msgspec
import pytest
from conftest import cli

from tartarus_py.config import RunParams
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.ipm.registry import digest

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "tartarus-example-plugins"
RUN = ["--nodes", "10", "--runs", "1", "--schemes", "ipkt", "--ipkts", "2", "--quiet"]


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The example package, built and installed (its wheel, its entry points) into a folder
    of its own: a process with it on PYTHONPATH has the plugins, this one does not."""
    tmp = tmp_path_factory.mktemp("plugins")
    src = tmp / "src"
    shutil.copytree(EXAMPLE, src)  # the build leaves build/ and *.egg-info beside the source
    target = tmp / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
         "--no-build-isolation", "--target", str(target), str(src)],
        check=True, capture_output=True, timeout=180,
    )  # fmt: skip
    assert (target / "tartarus_example").is_dir()
    return target


def _env(marker_env: dict, *paths: Path) -> dict:
    return {**marker_env, "PYTHONPATH": os.pathsep.join(map(str, paths))}


def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("backend", ["sim", "zenoh"])
def test_the_example_policy_and_task_run_on_both_backends(installed, tmp_path, marker, backend):
    _, env = marker
    out = tmp_path / "o"
    proc = cli("emulate", "--backend", backend, "--out", str(out), "--task", "xor", "--policy",
               "oldest-first", "--until", "cap", "--iterations", "40", *RUN,
               env=_env(env, installed))  # fmt: skip
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    (row,) = _rows(out)
    assert (row["task"], row["policy"], row["backend"]) == ("xor", "oldest-first", backend)
    assert row["migrations"] > 0 and row["rejected"] == {}  # every host ran the program
    if backend == "zenoh":
        return  # what XOR changes is checked on sim, the same row builder
    plain = tmp_path / "plain"
    proc = cli("emulate", "--backend", "sim", "--out", str(plain), "--until", "cap",
               "--iterations", "40", *RUN, env=env)  # fmt: skip
    assert proc.wait(timeout=300) == 0
    assert _rows(plain)[0]["curve"] != row["curve"]  # XOR is not OR


def test_the_example_learner_and_body_are_found_too(installed, tmp_path, marker):
    _, env = marker
    e = _env(env, installed)
    proc = cli("emulate", "--out", str(tmp_path / "e"), "--learner", "hill-climber",
               "--iterations", "40", "--until", "cap", *RUN, env=e)  # fmt: skip
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert _rows(tmp_path / "e")[0]["learner"] == "hill-climber"
    proc = cli("learn", "--body", "point", "--robots", "2", "--iterations", "10",
               "--test-steps", "30", "--runs", "1", "--quiet", "--out", str(tmp_path / "l"),
               env=e)  # fmt: skip
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    (row,) = _rows(tmp_path / "l")
    assert {d["body"] for d in row["robots_detail"]} == {"point"} and row["body"] == "point"


def _fake(tmp: Path, name: str, entry_points: str, modules: dict[str, str]) -> Path:
    """A distribution installed by hand: its dist-info and its modules."""
    site = tmp / name
    info = site / f"{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(entry_points)
    for mod, text in modules.items():
        (site / f"{mod}.py").write_text(text)
    return site


def test_a_plugin_that_fails_to_import_or_whose_digest_does_not_match_is_one_line(
    installed, tmp_path, monkeypatch, capsys
):
    from tartarus_py.cli import main
    from tartarus_py.core import plugins

    site = _fake(
        tmp_path,
        "broken",
        "[tartarus.tasks]\nbroken = nowhere_at_all.tasks:Thing\nboom = boom_task:Boom\n\n"
        "[tartarus.policies]\nrepinned = repinned_policy\nnosource = nosource_policy\n",
        {
            "repinned_policy": "source = 'def exchange(a, b): return None'\nsha256 = '0' * 64\n",
            "nosource_policy": "answer = 42\n",
            "boom_task": "class Boom:\n    def __init__(self, params):\n        1 / 0\n",
        },
    )
    # In this process, as installed: both folders on the path, the entry points looked up anew.
    for path in (installed, site):
        monkeypatch.syspath_prepend(str(path))
    plugins._points.cache_clear()
    try:
        for args, message in (
            (["--task", "broken"], "plugin 'broken' (tartarus.tasks: nowhere_at_all.tasks:Thing) "
             "failed to import: ModuleNotFoundError"),
            (["--policy", "repinned"], "iPkt program 'repinned': its source does not match the "
             "digest its plugin pinned"),
            (["--policy", "nosource"], "policy plugin 'nosource' gives no program source"),
            (["--task", "boom"], "the task 'boom' plugin fails: ZeroDivisionError"),
            (["--task", "xorr"], "unknown value 'xorr' (choose from or-gate, boom, broken, xor)"),
        ):  # fmt: skip
            assert main(["emulate", "--out", str(tmp_path / "o"), *RUN, *args]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and message in err and "Traceback" not in err, err
    finally:
        plugins._points.cache_clear()  # the next test sees what is installed, not these
    assert not (tmp_path / "o").exists()


def test_a_spec_carries_the_programs_source_and_digest_and_nodes_check_it():
    from tartarus_py.ipm.registry import register_policy

    src = "def exchange(a, b): return 'offer'\ndef ready(d, f, p): return True\n"
    src += "def choose(v, c, r): return min(c)\n"
    register_policy("spec-test", src)
    p = RunParams(policy="spec-test")
    from tartarus_py.experiments.base import policy_programs

    programs = policy_programs("spec-test")
    assert programs == (("spec-test", src, digest(src)),)
    spec = RunSpec.make(8, "ipkt", 1, params=p)
    assert spec.programs == programs  # the factory carries the policy's programs
    data = OrGateSharing(spec).encode()
    assert OrGateSharing.decode(data).registry.program("spec-test").sha256 == digest(src)
    forged = msgspec.msgpack.decode(data)
    forged["programs"][0][1] = src + "\nimport os\n"  # another source under the same digest
    with pytest.raises(ValueError, match="does not match its digest"):
        OrGateSharing.decode(msgspec.msgpack.encode(forged))


def test_tartarus_plugins_lists_without_importing_and_check_tries_each(
    installed, tmp_path, monkeypatch, capsys
):
    from tartarus_py.cli import main
    from tartarus_py.core import plugins

    site = _fake(
        tmp_path,
        "broken",
        "[tartarus.tasks]\nbroken = nowhere_at_all.tasks:Thing\nboom = boom_task:Boom\n\n"
        "[tartarus.policies]\nrepinned = repinned_policy\nrandom = repinned_policy\n",
        {
            "repinned_policy": "source = 'def exchange(a, b): return None'\nsha256 = '0' * 64\n",
            "boom_task": "class Boom:\n    def __init__(self, params):\n        1 / 0\n",
        },
    )
    for path in (installed, site):
        monkeypatch.syspath_prepend(str(path))
    for mod in ("boom_task", "repinned_policy"):
        monkeypatch.delitem(sys.modules, mod, raising=False)
    plugins._points.cache_clear()
    try:
        assert main(["plugins"]) == 0
        listed = capsys.readouterr().out
        assert "boom_task" not in sys.modules and "repinned_policy" not in sys.modules
        for name in ("oldest-first", "repinned", "xor", "boom", "broken", "hill-climber", "point"):
            assert f"  {name} " in listed, listed
        # --help names what is installed here.
        with pytest.raises(SystemExit):
            main(["emulate", "--help"])
        helptext = " ".join(capsys.readouterr().out.split())
        assert "here: or-gate, boom, broken, xor" in helptext, helptext
        assert main(["plugins", "--check"]) == 2
        lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines() if "  " in ln}
        from tartarus_example import oldest_first

        good = digest(oldest_first.source)
        assert f'ok, pinned: sha256 = "{good}"' in lines["oldest-first"], lines
        bad = digest("def exchange(a, b): return None")
        assert "FAILED" in lines["repinned"] and f'pin sha256 = "{bad}"' in lines["repinned"]
        assert "FAILED" in lines["broken"] and "ModuleNotFoundError" in lines["broken"]
        assert "FAILED" in lines["boom"] and "ZeroDivisionError" in lines["boom"]
        assert "ok, built" in lines["xor"] and "ok, callable" in lines["point"], lines
        assert "FAILED" in lines["random"] and "shadowed by the built-in" in lines["random"]
    finally:
        plugins._points.cache_clear()
