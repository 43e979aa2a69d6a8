"""`tartarus study` (tartarus_py/study/): the protocol parser refuses what it does not know,
every claim of the shipped protocol holds on data that supports it and fails on data that
does not, an interrupted study resumes to the same claims.csv."""

import csv
import dataclasses
import signal
import time

import numpy as np
import pytest
from conftest import cli

from tartarus_py.config import ConfigError
from tartarus_py.study.claims import evaluate
from tartarus_py.study.protocol import load_protocol, preset

PAPER = load_protocol(preset("paper"))

# --- the protocol --------------------------------------------------------------------------------

SMALL = """
name = "small"
runs = 3
[seeds]
development = [0]
confirmation = [11]
[conditions.b]
experiment = "emulate"
params = { nodes = 10, scheme = "bcast" }
[conditions.i]
experiment = "emulate"
params = { nodes = 10, scheme = "ipkt", ipkts = 2 }
[conditions.s1]
experiment = "learn"
params = { scenario = "s1", iterations = 12, test_steps = 30, test_episodes = 1 }
[conditions.s1-off]
experiment = "learn"
params = { scenario = "s1", iterations = 12, test_steps = 30, test_episodes = 1, evolution = "off" }
[[claims]]
id = "gamma"
hypothesis = "iPkts communicate less"
metric = "gamma"
test = "paired"
a = "i"
b = "b"
alternative = "less"
[[claims]]
id = "kinds"
hypothesis = "open and obstacle antibodies"
metric = "open_and_obstacle"
test = "rate"
a = "s1"
controls = ["s1-off"]
[[sensitivity]]
param = "tolerance"
values = [0.3]
claims = ["gamma"]
runs = 2
"""


def _toml(text, tmp_path, name="p.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_shipped_protocol_parses_and_confirms_on_seeds_development_never_used():
    assert PAPER.claims and PAPER.sensitivity
    assert not set(PAPER.confirmation) & set(PAPER.development)
    assert {c.paper for c in PAPER.claims} >= {"1", "2", "3", "4", "sharing"}


@pytest.mark.parametrize(
    "change, message",
    [
        (("runs = 3", "runs = 3\ncolour = 'red'"), "unknown key 'colour'"),
        (('metric = "gamma"', 'metric = "gamma_avg"'), "unknown metric 'gamma_avg'"),
        (('test = "paired"', 'test = "t-test"'), "unknown test 't-test'"),
        (('a = "i"', 'a = "x"'), "unknown condition 'x'"),
        (("confirmation = [11]", "confirmation = [0]"), "was used in development"),
        (('scheme = "bcast"', 'scheme = "flood"'), "condition 'b'"),
        (("nodes = 10, scheme", "nodes = 10, runs = 4, scheme"), "set by the study"),
        (('alternative = "less"', 'alternative = "smaller"'), "alternative"),
        (('claims = ["gamma"]', 'claims = ["nope"]'), "unknown claim 'nope'"),
        (("values = [0.3]", "values = [7.0]"), "tolerance"),
        (("values = [0.3]", "values = []"), "'values' is empty"),
        (('param = "tolerance"', 'param = "seed"'), "set by the study"),
        (('controls = ["s1-off"]', 'controls = ["s1-off"]\nmin_rate = "x"'), "must be a number"),
        (('alternative = "less"', 'alternative = "less"\ncontrols = ["b"]'), "for a rate test"),
        (('a = "i"', 'a = ["i"]'), "a must be a string"),
        (('test = "paired"', 'test = "one-sample"'), "needs 'mu'"),
        (
            (
                'test = "paired"\na = "i"\nb = "b"',
                'test = "trend"\nconditions = ["b", "i"]\nfactor = "ipkts"',
            ),
            "sets no number for the trend's factor",
        ),
        (("runs = 3", "runs = 3\nbootstrap = 100000000000"), "bootstrap"),
        (("runs = 3", "runs = 3\n[verdict]\nseeds_agree = 2"), "seeds_agree"),
        (("runs = 3", "runs = 3\n[power]\ntarget = 1.5"), "power.target"),
        (("runs = 3", "runs = 3\n[power]\nmax_runs = 0"), "power.max_runs"),
        (
            ('controls = ["s1-off"]', 'controls = ["s1-off"]\nstructural_controls = ["b"]'),
            "not one of its controls",
        ),
        (('alternative = "less"', 'alternative = "less"\nstructural = "yes"'), "true or false"),
    ],
)
def test_the_parser_refuses_an_unknown_key_metric_test_or_value(tmp_path, change, message):
    text = SMALL.replace(*change)
    assert text != SMALL
    with pytest.raises(ConfigError, match=message):
        load_protocol(_toml(text, tmp_path))


@pytest.mark.slow
def test_a_bad_protocol_is_one_line_and_exit_status_2(tmp_path):
    bad = _toml(SMALL.replace('test = "paired"', 'test = "t-test"'), tmp_path)
    for args in ([str(bad)], [str(tmp_path / "missing.toml")], ["--preset", "nope"], []):
        proc = cli("study", *args, "--out", str(tmp_path / "out"))
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, err
        assert err.count("\n") == 1 and err.startswith("tartarus: error:"), err
    assert not (tmp_path / "out" / "runs").exists()


def test_an_invalid_toml_file_is_one_line(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_protocol(_toml("name = [", tmp_path))
    latin = tmp_path / "latin.toml"
    latin.write_bytes("name = 'caf\xe9'".encode("latin-1"))
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_protocol(latin)


# --- every claim of the shipped protocol can hold and can fail -----------------------------------


def _values(claim, supports, rng):
    """{condition: {(seed, run): value}} that support the claim (True), go against it
    (False), or show nothing either way (None: no shift)."""
    keys = [(7919, r) for r in range(20)]
    noise = lambda: {k: float(rng.normal(0, 0.05)) for k in keys}  # noqa: E731
    sign = 1.0 if claim.alternative == "greater" else -1.0
    if claim.test == "rate":
        hit = {k: 1.0 for k in keys}
        half = {k: float(r % 2) for k, r in zip(keys, range(20), strict=True)}
        miss = {k: 0.0 for k in keys}
        vals = {claim.a: hit if supports else half}
        vals |= dict.fromkeys(claim.controls, miss)
        return vals
    if claim.test == "trend":
        out = {}
        same = noise()
        for j, name in enumerate(claim.conditions):
            if supports is None:  # the same runs at every level: no trend at all
                out[name] = dict(same)
                continue
            level = sign * j if supports else -sign * j
            out[name] = {k: level + v for k, v in noise().items()}
        return out
    base = noise()
    shift = (1.0 if supports else 0.0 if supports is None else -1.0) * sign
    if claim.test == "one-sample":
        if supports is None:
            return {
                claim.a: {
                    k: claim.mu + (0.1 if r % 2 else -0.1) * (1 + r // 2)
                    for r, k in enumerate(keys)
                }
            }
        return {claim.a: {k: claim.mu + shift + v for k, v in base.items()}}
    b = {k: 5.0 + v for k, v in base.items()}
    if supports is None:  # differences of ±0.1 in equal numbers: no shift either way
        a = {k: b[k] + (0.1 if r % 2 else -0.1) * (1 + r // 2) for r, k in enumerate(keys)}
        return {claim.a: a, claim.b: b}
    a = {k: 5.0 + shift + v for k, v in noise().items()}
    return {claim.a: a, claim.b: b}


def _factor(claim):
    """A trend's factor values in its conditions' order (5 %, 10 %, ...)."""
    by_name = {n: dict(PAPER.conditions[n].params)[claim.factor] for n in claim.conditions}
    return lambda name: by_name[name]


@pytest.mark.parametrize("claim", PAPER.claims, ids=lambda c: c.id)
def test_each_shipped_claim_holds_on_supporting_data_and_fails_on_data_against_it(claim):
    rng = np.random.default_rng(0)
    cases = [(True, "holds"), (False, "reversed" if claim.test != "rate" else "fails")]
    if claim.test != "rate":
        cases.append((None, "fails"))  # no effect either way
    for supports, verdict in cases:
        vals = _values(claim, supports, rng)
        rows = evaluate(claim, lambda n, v=vals: v[n], PAPER, factor=_factor(claim))
        assert rows[0].verdict == verdict, (supports, rows[0])
        assert rows[0].role == ("structural" if claim.structural else "evidence")
        if supports and claim.controls:  # it beats every control: evidence, not mechanism
            assert all(
                r.role in ("control", "structural control") and r.verdict == "holds"
                for r in rows[1:]
            )


def test_an_existence_check_that_passes_under_its_control_is_a_mechanism_check():
    claim = next(c for c in PAPER.claims if c.test == "rate" and c.controls)
    keys = [(7919, r) for r in range(20)]
    everywhere = {k: 1.0 for k in keys}
    rows = evaluate(claim, lambda n: everywhere, PAPER)
    assert rows[0].verdict == "holds" and rows[0].role == "mechanism check"
    assert all(r.verdict == "fails" for r in rows[1:])  # no better than its controls


def test_a_behaviour_that_never_occurs_is_not_reproduced():
    claim = next(c for c in PAPER.claims if c.absent is not None)
    zeros = {(7919, r): 0.0 for r in range(20)}
    (row,) = evaluate(claim, lambda n: zeros, PAPER)
    assert row.verdict == "not reproduced"
    rate = next(c for c in PAPER.claims if c.test == "rate")
    rows = evaluate(rate, lambda n: zeros, PAPER)
    assert rows[0].verdict == "not reproduced"
    (none,) = evaluate(claim, lambda n: {}, PAPER)  # nothing could be measured
    assert none.verdict == "not reproduced"


def test_claims_are_paired_by_seed_and_run():
    claim = next(c for c in PAPER.claims if c.id == "4-s2")
    a = {(7919, r): float(r) + 0.5 for r in range(20)}  # a beats b in every pair...
    b = {(7919, r): float(r) for r in range(20)}  # ...though the groups overlap
    (row,) = evaluate(claim, lambda n: a if n == claim.a else b, PAPER)
    assert row.verdict == "holds" and row.p < 1e-4 and row.runs == 20
    unpaired = dataclasses.replace(claim, test="unpaired")  # the same values, pairs ignored
    (row,) = evaluate(unpaired, lambda n: a if n == claim.a else b, PAPER)
    assert row.verdict == "fails"


# --- running a study ----------------------------------------------------------------------------


def _claims_csv(out):
    with open(out / "claims.csv") as fh:
        return list(csv.reader(fh))


@pytest.mark.slow
def test_a_study_interrupted_and_resumed_gives_the_same_claims(tmp_path, marker):
    _, env = marker
    protocol = _toml(SMALL, tmp_path)
    whole = tmp_path / "whole"
    proc = cli("study", str(protocol), "--out", str(whole), "--quiet", "--jobs", "2", env=env)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    rows = _claims_csv(whole)
    assert rows[0][:9] == [
        "claim", "paper", "condition", "verdict", "effect", "ci_low", "ci_high", "p", "runs",
    ]  # fmt: skip
    assert {r[0] for r in rows[1:]} == {"gamma", "kinds"}
    assert any(r[11] == "sensitivity" for r in rows[1:])
    report = (whole / "report.md").read_text()
    assert report.startswith("# Study: small")
    assert "A quick look" in report  # 2-3 runs: no paired test can pass, and it says so
    assert not (whole / "sharing.csv").exists()  # no sharing conditions: no empty file

    cut = tmp_path / "cut"
    proc = cli("study", str(protocol), "--out", str(cut), "--quiet", "--jobs", "1", env=env)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # interrupt once some, not all, runs are written
        done = sum(p.read_text().count("\n") for p in cut.glob("runs/*/runs.jsonl"))
        if done >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "to resume" in err and not (cut / "claims.csv").exists()
    proc = cli("study", str(protocol), "--out", str(cut), "--quiet", "--jobs", "2", env=env)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert _claims_csv(cut) == rows


@pytest.mark.slow
def test_a_folder_holding_another_protocols_runs_is_refused_and_kept(tmp_path):
    text = (
        SMALL.split("[conditions.s1]")[0]
        + SMALL[SMALL.index("[[claims]]") :].split('[[claims]]\nid = "kinds"')[0]
    )
    first = _toml(text, tmp_path)
    out = tmp_path / "out"
    proc = cli("study", str(first), "--out", str(out), "--quiet", "--jobs", "1")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    before = {p: p.read_bytes() for p in out.rglob("runs.jsonl")}
    changed = _toml(text.replace("nodes = 10, scheme", "nodes = 12, scheme"), tmp_path, "q.toml")
    proc = cli("study", str(changed), "--out", str(out), "--quiet")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "holds a different sweep" in err and err.count("\n") == 1
    assert {p: p.read_bytes() for p in out.rglob("runs.jsonl")} == before


# --- verdicts: reversed, structural, dropped pairs, Holm, seeds that agree, power -------------


def _paired_claim(**kw):
    base = dict(
        id="c", paper="4", hypothesis="a beats b", metric="test_reward", test="paired", a="a", b="b"
    )
    base |= {"alternative": "greater", "structural": False}
    return dataclasses.replace(PAPER.claims[0], **{**base, **kw})


def test_a_paired_claim_counts_the_pairs_it_drops_and_tests_the_rest():
    a = {(1, r): 1.0 + r for r in range(12)}
    b = {(1, r): 0.5 + r for r in range(12) if r not in (3, 7)}  # runs 3 and 7: no value
    (row,) = evaluate(_paired_claim(), lambda n: a if n == "a" else b, PAPER)
    assert row.runs == 10 and row.dropped == 2 and row.verdict == "holds"
    # a condition with fewer runs planned drops nothing: its missing runs are no pairs
    short = {k: v for k, v in a.items() if k[1] < 6}
    (row,) = evaluate(_paired_claim(), lambda n: short if n == "a" else b, PAPER)
    assert row.runs == 5 and row.dropped == 1  # run 3 of b, within both counts
    assert row.hl == 0.5 and row.hl_low <= 0.5 <= row.hl_high


def test_a_structural_claim_is_never_evidence():
    claim = next(c for c in PAPER.claims if c.structural)
    vals = {
        claim.a: {(1, r): 10.0 + r for r in range(20)},
        claim.b: {(1, r): float(r) for r in range(20)},
    }
    (row,) = evaluate(claim, lambda n: vals[n], PAPER)
    assert row.verdict == "holds" and row.role == "structural"
    reselect = next(c for c in PAPER.claims if c.structural_controls)
    hits = {k: 1.0 for k in range(20)}
    vals = {
        reselect.a: {(1, r): 1.0 for r in hits},
        **{c: {(1, r): 0.0 for r in hits} for c in reselect.controls},
    }
    rows = evaluate(reselect, lambda n: vals[n], PAPER)
    roles = {r.condition.split(" vs ")[-1]: r.role for r in rows[1:]}
    assert roles == {"s3-immune-evo-off": "control", "s3-immune-reset": "structural control"}


def test_holm_decides_a_confirmatory_verdict_and_reversed_needs_the_same_strength():
    from tartarus_py.study.claims import adjust

    rng = np.random.default_rng(3)
    rows = []
    for k, shift in enumerate([0.0, 0.0, 0.0, 0.0, 0.55]):  # one modest effect among nulls
        b = rng.normal(0, 1, 30)
        a = b + shift + rng.normal(0, 1, 30)
        vals = {
            "a": {(1, r): float(v) for r, v in enumerate(a)},
            "b": {(1, r): float(v) for r, v in enumerate(b)},
        }
        (row,) = evaluate(_paired_claim(id=f"c{k}"), lambda n, v=vals: v[n], PAPER)
        rows.append(row)
    raw = rows[-1]
    assert raw.verdict == "holds" and raw.p < 0.05
    adjusted = adjust(rows, 0.05)
    assert all(r.p_holm is not None and r.p_holm >= r.p for r in adjusted)
    assert adjusted[-1].p_holm == pytest.approx(min(1.0, 5 * raw.p)) or adjusted[-1].p_holm > raw.p
    exploratory = [dataclasses.replace(r, status="exploratory") for r in rows]
    assert adjust(exploratory, 0.05) == exploratory  # no family: every row keeps its own


def test_a_pooled_verdict_needs_the_seeds_to_agree():
    from tartarus_py.study.run import _seed_rule, points_claimed_way

    claim = _paired_claim()
    (row,) = evaluate(claim, lambda n: {(1, r): float(r + (n == "a")) for r in range(20)}, PAPER)
    assert row.verdict == "holds" and points_claimed_way(row, claim)
    one = dataclasses.replace(row, seeds_agree="1/3")
    assert _seed_rule(one, 2).verdict == "fails" and _seed_rule(one, 1).verdict == "holds"


def test_runs_are_planned_for_the_power_target_and_a_cap_too_low_is_refused():
    from tartarus_py.study.power import check_plan, plan_runs

    rng = np.random.default_rng(0)
    claim = _paired_claim(status="confirmatory")
    protocol = dataclasses.replace(PAPER, claims=(claim,), power_sims=200)
    big = {
        "a": {(0, r): float(v) for r, v in enumerate(rng.normal(1.0, 1.0, 40))},
        "b": {(0, r): 0.0 for r in range(40)},
    }
    (row,) = plan_runs(protocol, lambda m: lambda n: big[n], seeds=3)
    assert row.runs_per_seed is not None and row.runs_per_seed <= 10 and row.power >= 0.8
    tiny = {
        "a": {(0, r): float(v) for r, v in enumerate(rng.normal(0.02, 1.0, 40))},
        "b": {(0, r): 0.0 for r in range(40)},
    }
    capped = dataclasses.replace(protocol, max_runs=20)
    rows = plan_runs(capped, lambda m: lambda n: tiny[n], seeds=3)
    assert rows[0].runs_per_seed is None
    with pytest.raises(ConfigError, match="cannot reach power 0.8"):
        check_plan(capped, rows)


@pytest.mark.slow
def test_a_power_the_run_cap_cannot_reach_is_one_line_and_status_2(tmp_path):
    """--plan-runs on a claim that compares two identical conditions: no run count can power
    it, so the protocol is refused (after its development runs, which are kept)."""
    text = SMALL.replace("runs = 3\n", "runs = 3\n[power]\nmax_runs = 10\nsims = 50\n", 1)
    text = (
        text.replace('a = "i"\nb = "b"', 'a = "s1"\nb = "s1-same"', 1)
        .replace('metric = "gamma"', 'metric = "test_reward"', 1)
        .replace('alternative = "less"', 'alternative = "greater"', 1)
    )
    text += (
        '\n[conditions.s1-same]\nexperiment = "learn"\n'
        'params = { scenario = "s1", iterations = 12, test_steps = 30, test_episodes = 1, '
        "tau = 100 }\n"
    )
    text = text.replace(
        '[[sensitivity]]\nparam = "tolerance"\nvalues = [0.3]\nclaims = ["gamma"]\nruns = 2\n', ""
    )
    proc = cli(
        "study", str(_toml(text, tmp_path)), "--plan-runs", "--quiet", "--out", str(tmp_path / "o")
    )
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 2, (out, err)
    assert err.count("\n") == 1 and "cannot reach power" in err and "'gamma'" in err, err
    assert (tmp_path / "o" / "power.csv").exists()  # what it found is written first


def test_report_numbers_keep_three_significant_digits_never_rounding_to_an_integer():
    from tartarus_py.study.report import _g

    assert [_g(v) for v in (1.997, 0.5, 12.5, 2.0, 0.001234, 0.0, 150.4)] == [
        "2.00", "0.500", "12.5", "2.00", "0.00123", "0", "150",
    ]  # fmt: skip
    assert _g(99.96) == "100" and _g(None) == "—" and _g(3) == "3"


def test_the_console_shows_each_claims_effect_ci_and_p():
    from tartarus_py.study.claims import ClaimRow
    from tartarus_py.study.report import _console_line

    r = ClaimRow("4-s2", "4", "s2", "holds", 0.412, 0.1, 0.73, 0.0123, 30, "3", "confirmatory",
                 "evidence", "mann-whitney", "x", 1.0, 0.6, "h", p_holm=0.049)  # fmt: skip
    assert _console_line(r) == (
        "[holds] 4-s2 s2: effect 0.412 [0.100, 0.730], p 0.0123 (Holm 0.0490), 30 runs"
    )
    r = ClaimRow("exists", "4", "s3", "not reproduced", None, None, None, None, 9, "3",
                 "exploratory", "control", "rate", "x", None, None, "h")  # fmt: skip
    assert _console_line(r) == "[not reproduced] exists s3 (control): no effect measured, 9 runs"


def test_claims_picks_claims_their_conditions_and_their_sensitivity_and_names_a_wrong_id(
    tmp_path,
):
    protocol = load_protocol(_toml(SMALL, tmp_path))
    only = protocol.only(("gamma",))
    assert [c.id for c in only.claims] == ["gamma"]
    assert set(only.conditions) == {"b", "i"} and [s.claims for s in only.sensitivity] == [
        ("gamma",)
    ]
    assert protocol.only(("kinds",)).sensitivity == ()
    with pytest.raises(ConfigError, match=r"^--claims: the protocol has no claim 'gama'; did"):
        protocol.only(("gama",))


def test_seeds_of_ones_own_or_a_subset_of_claims_are_exploratory_and_say_why(tmp_path, capsys):
    from tartarus_py.cli import main

    text = SMALL.replace("runs = 3", "runs = 2")
    protocol = str(_toml(text, tmp_path))
    base = ["study", protocol, "--quiet", "--jobs", "1"]
    assert main([*base, "--claims", "gamma", "--seeds", "5,6", "--out", str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("Every result is exploratory: only claims gamma were tested")
    assert "seeds 5, 6, not the protocol's confirmation seeds" in first
    assert "[" in out.splitlines()[1] and "gamma" in out and "kinds" not in out
    report = (tmp_path / "a" / "report.md").read_text()
    assert "given (--seeds) base seeds 5, 6" in report and "## Confirmatory claims" not in report
    folders = sorted(p.name for p in (tmp_path / "a" / "runs").iterdir())
    assert folders == [  # no run of the learning conditions only `kinds` reads
        f"{c}{v}@{s}" for c in ("b", "i") for v in (".tolerance=0.3", "") for s in (5, 6)
    ]
    # the protocol's own confirmation seed, a subset of claims: exploratory all the same
    assert main([*base, "--claims", "gamma", "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr().out.startswith("Every result is exploratory: only claims gamma")
    for bad, says in (
        (["--seeds", "5,x"], "--seeds: expected confirmation, development or seeds like"),
        (["--seeds", "-1"], "--seeds: expected"),
        (["--claims", "gamma,"], "--claims: expected claim ids"),
        (["--claims", "nope"], "--claims: the protocol has no claim 'nope'"),
        (["--plan-runs", "--seeds", "5"], "--seeds: --plan-runs runs the development seeds"),
    ):
        assert main([*base, *bad, "--out", str(tmp_path / "c")]) == 2
        err = capsys.readouterr().err
        assert says in err and err.count("\n") == 1
    assert not (tmp_path / "c").exists()
