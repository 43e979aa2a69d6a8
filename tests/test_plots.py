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

    from tartarus_py.analysis import learn_plots, plots, scaling, study_plots
    from tartarus_py.analysis.style import PALETTE, series

    figures = [plots.draw_figure, scaling.draw_scaling, study_plots.effects_figure,
               study_plots.sensitivity_figure, study_plots.sharing_figure,
               learn_plots.evolution_figure,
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


def test_the_style_file_is_the_house_style_and_its_palette():
    import matplotlib

    from tartarus_py.analysis.style import PALETTE, STYLE_FILE, style

    rc = matplotlib.rc_params_from_file(str(STYLE_FILE), use_default_template=False)
    assert [c.upper() for c in rc["axes.prop_cycle"].by_key()["color"]] == list(PALETTE)
    with style():  # what every figure is drawn inside is what a user's style.use gives
        assert all(matplotlib.rcParams[k] == v for k, v in rc.items())


def _sweep(sizes, runs=3):
    rows = []
    for n in sizes:
        for r in range(runs):
            rows.append(run_one(spec(nodes=n, scheme="bcast", run=r, iterations=60)))
            rows.append(run_one(spec(nodes=n, scheme="ipkt", ipkts=max(1, n // 10), run=r,
                                     iterations=60)))  # fmt: skip
    return rows


def test_the_scaling_figure_draws_each_metrics_mean_and_ci_against_n(tmp_path):
    import csv
    import math
    from statistics import fmean, stdev

    from scipy.stats import t

    from tartarus_py.analysis.scaling import draw_scaling

    rows = _sweep((10, 20))
    specs = {"10%": {10: 1, 20: 2}}  # one iPkt line across sizes, as the sweep's spec gives
    png, data = draw_scaling(rows, tmp_path / "s.png", ("gamma", "bytes"), specs)
    assert png.read_bytes()[:4] == b"\x89PNG"
    with open(data, newline="") as fh:
        drawn = list(csv.DictReader(fh))
    assert {(d["line"], d["nodes"], d["metric"]) for d in drawn} == {
        (line, str(n), m) for line in ("b-cast", "iPkt 10%") for n in (10, 20)
        for m in ("gamma", "bytes")
    }  # fmt: skip
    g = [r["gamma"] for r in rows if r["nodes"] == 20 and r["scheme"] == "ipkt"]
    (cell,) = [d for d in drawn if d["line"] == "iPkt 10%" and d["nodes"] == "20"
               and d["metric"] == "gamma"]  # fmt: skip
    assert float(cell["mean"]) == fmean(g) and int(cell["runs"]) == 3
    assert math.isclose(float(cell["ci95"]), t.ppf(0.975, 2) * stdev(g) / math.sqrt(3))
    b = [r["bytes"] / 10 for r in rows if r["nodes"] == 10 and r["scheme"] == "bcast"]
    (cell,) = [d for d in drawn if d["line"] == "b-cast" and d["nodes"] == "10"
               and d["metric"] == "bytes"]  # fmt: skip
    assert math.isclose(float(cell["mean"]), fmean(b))  # per node


def test_many_sizes_wrap_the_bar_figure_into_rows(tmp_path):
    from matplotlib.image import imread

    few, many = _sweep((6, 8), 1), _sweep((6, 8, 10, 12, 14, 16), 1)
    (a,) = draw_figure(few, tmp_path / "few", formats=("png",))
    (b,) = draw_figure(many, tmp_path / "many", formats=("png",))
    (ha, wa), (hb, wb) = imread(a).shape[:2], imread(b).shape[:2]
    assert hb > 1.7 * ha and wb < 2.5 * wa, ((ha, wa), (hb, wb))  # two rows, not a strip


def test_a_line_missing_from_the_first_panel_is_still_in_the_legend(tmp_path):
    from tartarus_py.analysis.scaling import draw_scaling

    rows = _sweep((10, 20), 2)
    for r in rows:
        if r["scheme"] == "ipkt":
            r["censored"] = True  # no η for iPkts: its line is in the γ panel only
    svg, _ = draw_scaling(rows, tmp_path / "s.svg", ("eta", "gamma"))
    text = svg.read_text()
    assert "iPkt-1" in text and "iPkt-2" in text, "the iPkt lines lost their legend entries"
