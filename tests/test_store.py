import json

from tartarus_py.analysis.store import RunWriter, read_runs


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


def test_foreign_lines_are_skipped(tmp_path):
    path = tmp_path / "runs.jsonl"
    path.write_text('not json\n[1, 2]\n{"nodes": 1}\n' + json.dumps(_row(5)) + "\n")
    assert [r["run"] for r in read_runs(path)] == [5]
