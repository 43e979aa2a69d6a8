import json

import pytest

from tartarus_py.results.store import ResultsError, RunWriter, atomic, complete_rows, read_runs


def _row(run):
    return {
        "nodes": 20,
        "scheme": "bcast",
        "ipkts": 0,
        "run": run,
        "seed": 0,
        "gamma": 1.0,
        "eta": 2.0,
        "censored": False,
    }


def test_torn_last_line_is_ignored_and_cut_before_appending(tmp_path):
    path = tmp_path / "runs.jsonl"
    with RunWriter(path) as w:
        w.write(_row(0))
        w.write(_row(1))
    with open(path, "ab") as fh:
        fh.write(b'{"nodes": 20, "sch')  # a killed writer
    assert [r["run"] for r in read_runs(path)] == [0, 1]
    with RunWriter(path) as w:
        w.write(_row(2))
    lines = path.read_text().splitlines()
    assert [json.loads(x)["run"] for x in lines] == [0, 1, 2]


@pytest.mark.parametrize("bad", ["not json", "[1, 2]", '{"nodes": 1}'])
def test_a_line_that_is_not_a_row_is_named_not_skipped(tmp_path, bad):
    path = tmp_path / "runs.jsonl"
    path.write_text(json.dumps(_row(4)) + "\n" + bad + "\n" + json.dumps(_row(5)) + "\n")
    with pytest.raises(ResultsError, match="line 2 is not a results row"):
        read_runs(path)


def test_complete_rows_leave_out_runs_that_did_not_complete():
    rows = [_row(0), {**_row(1), "complete": False}, {**_row(2), "complete": True}]
    kept, broken = complete_rows(rows)
    assert [r["run"] for r in kept] == [0, 2] and broken == 1


def test_an_atomic_write_leaves_the_old_file_whole_when_it_fails(tmp_path):
    path = tmp_path / "summary.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError), atomic(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert path.read_text() == "old\n" and list(tmp_path.iterdir()) == [path]


# --- a results folder never writes through a link (issue 21, point 7) --------------------------


def _target(tmp_path):
    t = tmp_path / "elsewhere"
    t.write_bytes(b"precious")
    return t


def test_an_atomic_write_replaces_a_planted_link_and_leaves_its_target_alone(tmp_path):
    target, out = _target(tmp_path), tmp_path / "out"
    out.mkdir()
    (out / "summary.csv").symlink_to(target)
    (out / ".summary.csv.tmp").symlink_to(target)  # the temporary name of before
    with atomic(out / "summary.csv") as tmp:
        tmp.write_text("mine")
    assert target.read_bytes() == b"precious"
    assert not (out / "summary.csv").is_symlink() and (out / "summary.csv").read_text() == "mine"


@pytest.mark.parametrize("name", ["runs.jsonl", "events.jsonl"])
def test_appending_through_a_planted_link_is_refused_in_one_line(tmp_path, name):
    target, out = _target(tmp_path), tmp_path / "out"
    out.mkdir()
    (out / name).symlink_to(target)
    with pytest.raises(ResultsError, match="is a link: results are written only inside"):
        RunWriter(out / name)
    assert target.read_bytes() == b"precious"


def test_a_results_folder_with_a_planted_link_is_refused_before_anything_is_written(tmp_path):
    from tartarus_py.experiments.sweep import locked, open_results

    target, out = _target(tmp_path), tmp_path / "out"
    out.mkdir()
    (out / ".write-test").symlink_to(target)  # the fixed probe name of before: truncated it
    open_results(out, {"nodes": 20}, ())  # a random probe name: the link is not touched
    assert target.read_bytes() == b"precious"
    (out / ".lock").unlink(missing_ok=True)
    (out / ".lock").symlink_to(target)
    with pytest.raises(ResultsError, match="is a link"), locked(out):
        pass
    other = tmp_path / "out2"
    other.mkdir()
    elsewhere = tmp_path / "traces-elsewhere"
    elsewhere.mkdir()
    (other / "traces").symlink_to(elsewhere)
    with pytest.raises(ResultsError, match="traces' is a link"):
        open_results(other, {"nodes": 20}, ())
    assert list(elsewhere.iterdir()) == [] and not (other / "config.toml").exists()


def test_a_line_nested_thousands_deep_is_named_not_a_recursion_error(tmp_path):
    path = tmp_path / "runs.jsonl"
    path.write_text('{"a":' * 5000 + "1" + "}" * 5000 + "\n")
    with pytest.raises(ResultsError, match="line 1 is not a results row"):
        read_runs(path)


def test_an_atomic_write_gives_the_mode_a_new_file_would_have(tmp_path):
    import os

    mask = os.umask(0o022)
    os.umask(mask)
    with atomic(tmp_path / "summary.csv") as tmp:
        tmp.write_text("x")
    assert (tmp_path / "summary.csv").stat().st_mode & 0o777 == 0o666 & ~mask
