"""Results rows (tartarus_py/experiments/rows.py): one builder, every key documented in
docs/results.md with its meaning; sim and zenoh rows have the same keys (the zenoh tests
compare them)."""

import dataclasses
import re
from pathlib import Path

import pytest
from conftest import spec

from tartarus_py.config import LearnParams, RunParams
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.robots.experiment import LearnSpec, resolve
from tartarus_py.experiments.robots.runs import run_learn
from tartarus_py.experiments.rows import MEASURED, comparable

DOC = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()


def _documented(section: str) -> dict[str, str]:
    """{field: experiment column ('' for none)} of the tables under a '## section' heading."""
    body = DOC.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    out = {}
    for line in body.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not line.startswith("|") or cells[0] in ("field", "---"):
            continue
        for name in re.findall(r"`([a-z_0-9]+)`", cells[0]):
            out[name] = cells[1] if len(cells) == 3 else ""
    return out


FIELDS = {
    **_documented("Identity of a run"),
    **_documented("The experiment's own measures"),
    **_documented("Fields every row has"),
    **_documented("Measurements of this execution"),
}


def _check(row: dict, params: type, experiment: str) -> None:
    names = {f.name for f in dataclasses.fields(params)}
    undocumented = [k for k in row if k not in names and k not in FIELDS]
    assert not undocumented, undocumented
    missing = [k for k, e in FIELDS.items() if e in ("", "both", experiment) and k not in row]
    assert not missing, missing
    assert names <= set(row)  # every parameter of the run


def test_an_emulation_row_is_documented_field_by_field():
    row = run_one(spec(nodes=8, scheme="ipkt", ipkts=1, iterations=20, until="cap"))
    _check(row, RunParams, "orgate")
    assert row["backend"] == "sim" and row["run_id"] == "" and row["dead_nodes"] == []


def test_a_learning_row_and_its_events_are_documented_field_by_field():
    p = resolve(LearnParams(robots=2, sharing="bcast", iterations=6, test_steps=20), "immune")
    row, events = run_learn(LearnSpec.make(p, "immune"))
    _check(row, LearnParams, "robots")
    events_doc = set(re.findall(r"`([a-z_]+)`", DOC.split("## events.jsonl", 1)[1]))
    assert set(events[0]) <= events_doc, set(events[0]) - events_doc


def test_the_check_fails_on_an_undocumented_field():
    row = run_one(spec(nodes=4, scheme="bcast", iterations=5, until="cap"))
    with pytest.raises(AssertionError):
        _check({**row, "mood": "good"}, RunParams, "orgate")


def test_measured_fields_are_the_documented_measurements():
    assert set(MEASURED) == set(_documented("Measurements of this execution"))
    row = run_one(spec(nodes=4, scheme="bcast", iterations=5, until="cap"))
    assert not set(MEASURED) & set(comparable(row))


def test_a_run_whose_nodes_fell_behind_the_clock_is_flagged():
    from tartarus_py.experiments.rows import lag_warning

    on_time = {"max_lag": 2.4, "period": 0.1, "rewire_every": 5.0}  # a hiccup, caught up
    assert lag_warning([on_time, on_time]) is None
    late = lag_warning([on_time, {"max_lag": 37.2, "period": 0.1, "rewire_every": 5.0}])
    assert late is not None and "1 of 2 runs" in late and "37 iterations at --period 0.1" in late
