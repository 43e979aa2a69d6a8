"""Results as DataFrames (analysis/frames.py, `tartarus_py.load`)."""

import dataclasses
import gzip
import json
import sys

import pytest

import tartarus_py
from tartarus_py.config import LearnParams, RunParams
from tartarus_py.results.store import ResultsError

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("frames") / "sweep"
    rows = tartarus_py.sweep(out, nodes=(8,), runs=2, jobs=1, iterations=30, until="cap")
    return out, rows


def test_a_sweep_loads_a_row_per_run_with_every_parameter_and_flattened_measures(sweep):
    out, rows = sweep
    df = tartarus_py.load(out)
    assert len(df) == len(rows) == 6
    for name in (f.name for f in dataclasses.fields(RunParams)):
        assert name in df.columns, name
    assert list(df["gamma"]) == [r["gamma"] for r in rows]
    for kind in rows[0]["by_kind"]:
        for part in ("sends", "receives", "bytes_sent", "bytes_received"):
            column = df[f"by_kind.{kind}.{part}"]
            assert list(column) == [r["by_kind"][kind][part] for r in rows], (kind, part)
    assert df["curve"][0] == rows[0]["curve"]  # a list stays a list
    # The same file read directly, and its folder, give the same frame.
    pd.testing.assert_frame_equal(df, tartarus_py.load(out / "runs.jsonl"))


def test_a_learning_folder_flattens_each_light_conditions_test(tmp_path):
    rows, _ = tartarus_py.learn_sweep(
        tmp_path / "l", scenario="s1", runs=1, iterations=3, test_steps=10, robots=2
    )
    df = tartarus_py.load(tmp_path / "l")
    for name in (f.name for f in dataclasses.fields(LearnParams)):
        assert name in df.columns, name
    tests = [c for c in df.columns if c.startswith("test.")]
    assert tests
    for c in tests:
        _, light, measure = c.split(".")
        assert df[c][0] == rows[0]["test"][light][measure], c


def test_a_study_folder_loads_its_runs_file_or_else_each_conditions_folder(sweep, tmp_path):
    _, rows = sweep
    study = tmp_path / "study"
    study.mkdir()
    with gzip.open(study / "runs.jsonl.gz", "wt") as fh:
        for i, r in enumerate(rows):
            fh.write(json.dumps({"condition": f"c{i % 2}", "base_seed": 7, **r}) + "\n")
    df = tartarus_py.load(study)
    assert list(df["condition"]) == ["c0", "c1"] * 3 and set(df["base_seed"]) == {7}
    # Without the study's file: each condition's results folder, named.
    parts = tmp_path / "parts"
    for name in ("a", "b"):
        (parts / "runs" / name).mkdir(parents=True)
        (parts / "runs" / name / "runs.jsonl").write_text(
            "".join(json.dumps(r) + "\n" for r in rows[:2])
        )
    df = tartarus_py.load(parts)
    assert list(df["folder"]) == ["a", "a", "b", "b"]


def test_what_is_not_results_is_one_line_naming_it(tmp_path, sweep, monkeypatch):
    with pytest.raises(ResultsError, match="neither a results folder nor a runs file"):
        tartarus_py.load(tmp_path / "nowhere")
    with pytest.raises(ResultsError, match="holds no runs.jsonl"):
        tartarus_py.load(tmp_path)
    out, _ = sweep
    edited = tmp_path / "edited.jsonl"
    edited.write_text((out / "runs.jsonl").read_text() + '{"a": 1}\n')
    with pytest.raises(ResultsError, match="line 7 is not a results row"):
        tartarus_py.load(edited)
    (tmp_path / "bad.jsonl.gz").write_bytes(b"not gzip\n")
    with pytest.raises(ResultsError, match="cannot be read"):
        tartarus_py.load(tmp_path / "bad.jsonl.gz")
    good = bytearray(gzip.compress((out / "runs.jsonl").read_bytes()))
    good[30:200] = bytes(b ^ 0xFF for b in good[30:200])  # a gzip file, its deflate corrupt
    (tmp_path / "corrupt.jsonl.gz").write_bytes(bytes(good))
    with pytest.raises(ResultsError, match="cannot be read"):
        tartarus_py.load(tmp_path / "corrupt.jsonl.gz")
    monkeypatch.setitem(sys.modules, "pandas", None)  # as where pandas is not installed
    with pytest.raises(ModuleNotFoundError, match=r"pip install 'tartarus-py\[tables\]'"):
        tartarus_py.load(out)


def test_a_run_made_again_on_resume_is_one_row_as_the_sweep_reads_it(sweep, tmp_path):
    out, rows = sweep
    folder = tmp_path / "resumed"
    folder.mkdir()
    stale = {**rows[0], "complete": False, "gamma": -1.0}  # its first row, then the good one
    lines = [stale, *rows]
    (folder / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in lines))
    df = tartarus_py.load(folder)
    assert len(df) == len(rows) and -1.0 not in set(df["gamma"])
    assert list(df["gamma"]) == [r["gamma"] for r in rows]
