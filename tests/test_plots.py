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


def test_every_figure_has_its_data_beside_it_and_rounded_titles(tmp_path):
    import csv

    from tartarus_py.analysis.learn_plots import trajectory_figure
    from tartarus_py.analysis.stats import summarize

    rows = [run_one(spec(nodes=10, scheme="bcast", run=r, iterations=200)) for r in range(2)]
    draw_figure(rows, tmp_path / "fig")
    (cell,) = summarize(rows)
    with open(tmp_path / "fig.csv", newline="") as fh:
        (drawn,) = list(csv.DictReader(fh))
    # The bar's height and error bar, as drawn, redrawable from the CSV alone.
    assert float(drawn["gamma_mean"]) == cell["gamma_mean"]
    assert float(drawn["gamma_sd"]) == cell["gamma_sd"] and drawn["label"] == cell["label"]
    test = {
        "on": {
            "near_light": 0.4,
            "wall_contacts": 52 / 3,  # a mean over episodes: 17.333...
            "path": [[0.1, 0.1], [0.2, 0.15], [0.3, 0.3]],
            "pucks_start": [[0.5, 0.5]],
            "pucks_end": [[0.6, 0.5]],
        }
    }
    _, svg = trajectory_figure(test, 1.0, tmp_path / "trajectory")
    text = svg.read_text()
    assert "wall contacts 17.3" in text and "17.33" not in text
    with open(tmp_path / "trajectory.csv", newline="") as fh:
        points = list(csv.DictReader(fh))
    assert [(p["what"], float(p["x"])) for p in points] == [
        ("path", 0.1), ("path", 0.2), ("path", 0.3), ("pucks_start", 0.5), ("pucks_end", 0.6)
    ]  # fmt: skip


def test_every_figure_is_drawn_in_one_style_and_tells_its_series_apart_in_grayscale():
    from matplotlib.colors import to_rgb

    from tartarus_py.analysis import learn_plots, plots, study_plots
    from tartarus_py.analysis.style import PALETTE, series

    figures = [plots.draw_figure, study_plots.effects_figure, study_plots.sensitivity_figure,
               study_plots.sharing_figure, learn_plots.evolution_figure,
               learn_plots.repertoire_figure, learn_plots.trajectory_figure]  # fmt: skip
    assert all(hasattr(f, "__wrapped__") for f in figures)  # each drawn inside style()
    looks = [series(i) for i in range(len(PALETTE))]
    assert len({m for _, m in looks}) == len(looks)  # a marker each: no colour needed
    assert "#000000" not in {c for c, _ in looks}  # black marks the evolution figure's best

    def grey(c):
        r, g, b = to_rgb(c)
        return 0.299 * r + 0.587 * g + 0.114 * b

    # the sharing figure's two bars, γ and η: far apart in grayscale (and η is hatched)
    assert abs(grey(plots._GAMMA) - grey(plots._ETA)) > 0.2
