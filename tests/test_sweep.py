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


def test_each_experiments_spec_says_its_key_nodes_kind_and_cost_and_its_row_names_it():
    from tartarus_py.config import learn_from_mapping
    from tartarus_py.experiments.orgate.runs import plan, row_key, run_one
    from tartarus_py.experiments.robots.experiment import row_key as learn_row_key
    from tartarus_py.experiments.robots.runs import plan_learn, run_learn

    (emu,) = [s for s in plan(sweep_from_mapping(SMALL)) if s.scheme == "ipkt" and s.run == 1]
    assert (emu.nodes, emu.kind) == (8, "orgate") and emu.cost > 0
    assert row_key(run_one(emu)) == emu.key
    cfg = learn_from_mapping({"runs": 1, "robots": 2, "iterations": 3, "test_steps": 20})
    (learn,) = plan_learn(cfg)
    assert (learn.nodes, learn.kind) == (2, "robots") and learn.cost > emu.cost / 100
    row, _ = run_learn(learn)
    assert learn_row_key(row) == learn.key
