"""The Python API (tartarus_py/api.py), as a notebook uses it."""

import subprocess
import sys

import pytest
from conftest import spec

import tartarus_py
from tartarus_py.config import ConfigError
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.rows import comparable


def test_one_emulation_is_the_sweeps_run():
    row = tartarus_py.emulate(nodes=12, scheme="ipkt", ipkts=2, run=1, iterations=40, until="cap")
    ref = run_one(spec(nodes=12, scheme="ipkt", ipkts=2, run=1, iterations=40, until="cap"))
    assert comparable(row) == comparable(ref)


def test_a_sweep_and_a_learning_run_return_their_rows(tmp_path):
    rows = tartarus_py.sweep(tmp_path / "o", nodes=(10,), runs=2, ipkts=("1",), jobs=1)
    assert [(r["scheme"], r["run"]) for r in rows] == [
        ("bcast", 0),
        ("bcast", 1),
        ("ipkt", 0),
        ("ipkt", 1),
    ]
    assert (tmp_path / "o" / "runs.jsonl").exists() and (tmp_path / "o" / "config.toml").exists()
    row, events = tartarus_py.learn(scenario="s1", robots=2, iterations=5, test_steps=20)
    assert row["robots"] == 2 and len(events) == 2 * 5


def test_bad_parameters_raise_the_clis_one_line_error():
    with pytest.raises(ConfigError, match="--rewire-every: 0.0 is out of range"):
        tartarus_py.emulate(rewire_every=0)
    with pytest.raises(ConfigError, match="unknown parameter 'colour'"):
        tartarus_py.sweep(colour="red")
    with pytest.raises(ConfigError, match="one run has one controller"):
        tartarus_py.learn(controller="both")


@pytest.mark.slow
def test_importing_and_drawing_leave_matplotlibs_backend_alone():
    script = """
import sys, matplotlib
matplotlib.use("svg")
import tartarus_py
assert "matplotlib.pyplot" not in sys.modules
tartarus_py.sweep(nodes=(8,), runs=1, jobs=1, figures=True)
tartarus_py.learn_sweep(scenario="s1", runs=1, iterations=3, test_steps=10, figures=True)
print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
"""
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.split() == ["svg", "False"], out.stderr
