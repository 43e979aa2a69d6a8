"""Variant axes (--policy, --counting, --task, --learner take lists and sweep like --nodes)
and `tartarus merge` (config/emulate.py `variants`, experiments/merge.py)."""

import json
import os

import pytest

from tartarus_py.analysis.stats import check_claims, summarize
from tartarus_py.cli import main
from tartarus_py.config import ConfigError, load_toml, sweep_from_mapping, to_toml_mapping
from tartarus_py.experiments.merge import merge
from tartarus_py.experiments.orgate.runs import plan, run_sweep

SMALL = {"nodes": "8", "runs": 2, "ipkts": "2", "iterations": 60}


def _sweep(out, **extra):
    cfg = sweep_from_mapping({**SMALL, "jobs": 1, "out": str(out), **extra})
    return run_sweep(cfg, out)


@pytest.mark.parametrize(
    "raw", ["conscientious,random", ["conscientious", "random"], ("conscientious", "random")]
)
def test_an_axis_takes_a_list_from_a_flag_a_toml_key_or_the_api(raw):
    cfg = sweep_from_mapping({"policy": raw})
    assert cfg.variants == (("policy", ("conscientious", "random")),)
    assert [p.policy for p in cfg.variant_params()] == ["conscientious", "random"]
    assert to_toml_mapping(cfg)["policy"] == ["conscientious", "random"]
    # one value is one run parameter, as before: nothing swept, config.toml holds a scalar
    one = sweep_from_mapping({"policy": "random"})
    assert one.variants == () and to_toml_mapping(one)["policy"] == "random"
    assert sweep_from_mapping({"policy": "random,random"}).variants == ()


def test_a_bad_value_in_an_axis_names_its_flag_and_other_parameters_stay_single():
    with pytest.raises(ConfigError, match=r"^--policy: unknown value 'bogus'"):
        sweep_from_mapping({"policy": "random,bogus"})
    with pytest.raises(ConfigError, match=r"^--counting: expected a value or a comma"):
        sweep_from_mapping({"counting": "unicast,"})
    with pytest.raises(ConfigError, match=r"^--until: unknown value 'converged,cap'"):
        sweep_from_mapping({"until": "converged,cap"})


def test_variants_multiply_the_ipkt_runs_and_b_cast_runs_once_for_every_policy():
    cfg = sweep_from_mapping(
        {**SMALL, "policy": "conscientious,random", "counting": "unicast,radio"}
    )
    specs = plan(cfg)
    keys = [s.key for s in specs]
    assert len(keys) == len(set(keys))
    bcast = [s for s in specs if s.scheme == "bcast"]
    ipkt = [s for s in specs if s.scheme == "ipkt"]
    assert len(bcast) == 2 * 2 and len(ipkt) == 2 * 2 * 2  # counting x runs; x policy
    assert {s.params.counting for s in bcast} == {"unicast", "radio"}
    # paired runs: run r of every variant has the same seed
    assert {s.run_seed for s in ipkt if s.run == 1} == {bcast[1].run_seed}


def test_rows_summary_and_claims_say_their_variant(tmp_path):
    rows = _sweep(tmp_path / "v", policy="conscientious,random")
    assert {(r["scheme"], r["policy"]) for r in rows} >= {
        ("ipkt", "random"),
        ("bcast", "conscientious"),
    }
    labels = [s["label"] for s in summarize(rows)]
    assert labels == ["b-cast", "iPkt-2 conscientious", "iPkt-2 random"]
    claims = [c.claim for c in check_claims(rows)]
    assert claims == [
        "gamma(iPkt-2 conscientious) < gamma(b-cast)",
        "gamma(iPkt-2 random) < gamma(b-cast)",
    ]
    # the same rows read without the variant pooled both policies into one cell: it does not
    pooled = summarize([dict(r, policy="conscientious") for r in rows])
    assert [s["label"] for s in pooled] == ["b-cast", "iPkt-2"] and pooled[1]["runs"] == 4
    # resuming runs nothing; adding a variant runs only its own runs
    assert _sweep(tmp_path / "v", policy="conscientious,random") == rows
    more = _sweep(tmp_path / "v", policy="conscientious,random,least-recent")
    lines = (tmp_path / "v" / "runs.jsonl").read_text().splitlines()
    assert len(more) == len(lines) == len(rows) + 2


def test_merge_joins_folders_of_one_sweeps_parameters(tmp_path, capsys):
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    rows_a = _sweep(a)
    rows_b = _sweep(b, nodes="8,10", policy="random")
    done = merge([a, b], c)
    assert [s[1:] for s in done.sources] == [(4, 4, 0, 0), (8, 6, 2, 0)]  # b-cast N=8 twice
    got = [json.loads(line) for line in (c / "runs.jsonl").read_text().splitlines()]
    assert len(got) == 10 and got[:4] == rows_a
    assert {json.dumps(r, sort_keys=True) for r in got} <= {
        json.dumps(r, sort_keys=True) for r in rows_a + rows_b
    }
    cfg = load_toml(c / "config.toml")
    assert cfg["nodes"] == [8, 10] and cfg["policy"] == ["conscientious", "random"]
    # the merged folder resumes as one sweep: it makes only the runs no folder had
    again = run_sweep(sweep_from_mapping({**cfg, "jobs": 1}), c)
    assert len(again) == 12  # + iPkt conscientious at N = 10
    capsys.readouterr()
    assert main(["merge", str(a), str(b), "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "iPkt-2 random" in out and "2 already taken" in out
    assert (tmp_path / "d" / "figure.png").is_file() and (tmp_path / "d" / "summary.csv").is_file()


def test_merge_refuses_folders_of_other_parameters_and_writes_nothing(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    _sweep(a)
    _sweep(b, seed=3)
    before = sorted(os.listdir(tmp_path))
    assert main(["merge", str(a), str(b), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "differ in: seed" in err[0]
    assert sorted(os.listdir(tmp_path)) == before
    for argv, out, says in (
        ([a], "x", "at least two"),
        ([a, tmp_path / "none"], "x", "is not a results folder"),
        ([a, a], "x", "named twice"),
        ([a, b], "a", "is one of the folders merged"),
        ([a, b], "b", "is one of the folders merged"),
        ([a, a / "runs.jsonl"], "x", "is not a results folder"),
    ):
        assert main(["merge", *map(str, argv), "--out", str(tmp_path / out)]) == 2
        assert says in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    assert main(["merge", str(a), str(b), "--out", str(tmp_path / "full")]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "full" / "notes.txt").read_text() == "mine"


def test_merge_copies_plain_traces_and_never_reads_through_a_link(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _sweep(a, trace=True)
    _sweep(b, trace=True, policy="random")
    secret = tmp_path / "secret.npz"
    secret.write_bytes(b"not yours")
    victim = sorted((b / "traces").iterdir())[-1]
    victim.unlink()
    victim.symlink_to(secret)
    done = merge([a, b], tmp_path / "c")
    assert done.traces_missing == 1
    copied = sorted(p.name for p in (tmp_path / "c" / "traces").iterdir())
    assert victim.name not in copied and len(copied) == 5  # 6 runs kept, 1 trace refused
    rows = [json.loads(x) for x in (tmp_path / "c" / "runs.jsonl").read_text().splitlines()]
    assert sum(r["trace"] is None for r in rows) == 1
    assert all((tmp_path / "c" / r["trace"]).is_file() for r in rows if r["trace"])


def test_the_config_and_the_analysis_name_the_same_axes_in_the_same_order():
    from tartarus_py.analysis import stats
    from tartarus_py.config import AXES

    assert AXES == stats.AXES == ("counting", "policy", "task", "learner")


def test_merge_leaves_out_a_row_naming_no_run_and_takes_an_older_folder_at_its_defaults(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    rows_a = _sweep(a)
    _sweep(b, nodes="10")
    with open(b / "runs.jsonl", "a") as fh:  # a hand-edited row whose size is a list
        fh.write(json.dumps({**rows_a[0], "nodes": [8]}) + "\n")
    lines = (a / "config.toml").read_text().splitlines()  # a folder from before --max-dwell
    (a / "config.toml").write_text("\n".join(x for x in lines if not x.startswith("max-dwell")))
    done = merge([a, b], tmp_path / "c")
    assert [s[1:] for s in done.sources] == [(4, 4, 0, 0), (5, 4, 0, 1)]
