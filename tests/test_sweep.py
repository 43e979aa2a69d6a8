"""experiments/sweep.py: a results folder resumes only under its own config, and one written
before a parameter existed resumes when that parameter is at its default (a study folder
made before --nodes-per-process, say)."""

import pytest

from tartarus_py.config import ConfigError, sweep_from_mapping
from tartarus_py.experiments.orgate.runs import run_sweep

SMALL = {"nodes": "8", "runs": 2, "ipkts": "2", "iterations": 60, "jobs": 1}


def _drop(config, key):
    lines = config.read_text().splitlines()
    config.write_text("\n".join(ln for ln in lines if not ln.startswith(f"{key} =")) + "\n")


def test_a_folder_from_before_a_parameter_resumes_at_its_default_and_not_off_it(tmp_path):
    out = tmp_path / "o"
    rows = run_sweep(sweep_from_mapping({**SMALL, "out": str(out)}), out)
    for key in ("nodes-per-process", "max-dwell"):  # a zenoh setting, a run parameter
        _drop(out / "config.toml", key)
        assert run_sweep(sweep_from_mapping({**SMALL, "out": str(out)}), out) == rows
        _drop(out / "config.toml", key)
    with pytest.raises(ConfigError, match=r"holds a different sweep \(differs in: max-dwell\)"):
        run_sweep(sweep_from_mapping({**SMALL, "out": str(out), "max_dwell": 3}), out)
    assert (out / "runs.jsonl").read_text().count("\n") == len(rows)
