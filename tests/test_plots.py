from conftest import spec

from tartarus_py.analysis.plots import draw_figure
from tartarus_py.experiments.orgate.runs import run_one


def test_figure_with_censored_runs(tmp_path):
    rows = [run_one(spec(nodes=10, scheme="bcast", run=r, iterations=200)) for r in range(2)]
    rows += [run_one(spec(nodes=10, scheme="ipkt", ipkts=1, run=r, iterations=5)) for r in range(2)]
    assert all(r["censored"] for r in rows[2:])
    png, svg = draw_figure(rows, tmp_path / "fig")
    assert png.read_bytes()[:4] == b"\x89PNG"
    text = svg.read_text()
    assert "censored" in text and "b-cast" in text and "iPkt-1" in text
