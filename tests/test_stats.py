"""The paper's sharing claims (docs/architecture.md, "Claims", 1 and 2) on a smaller sweep,
decided by statistical tests over the runs, and the summary arithmetic."""

import math

import pytest

from tartarus_py.analysis.stats import check_claims, summarize
from tartarus_py.config import SweepConfig
from tartarus_py.experiments.orgate.runs import plan, run_one


@pytest.fixture(scope="module")
def small_sweep():
    cfg = SweepConfig(nodes=(20, 40), runs=10)
    return [run_one(s) for s in plan(cfg)]


@pytest.mark.slow
def test_ipm_costs_less_than_broadcast_and_more_ipkts_converge_faster(small_sweep):
    claims = check_claims(small_sweep)
    assert {c.nodes for c in claims} == {20, 40}
    assert len(claims) == 2 * (3 + 2)
    for c in claims:
        assert c.holds, c.line()


@pytest.mark.slow
def test_claims_fail_when_the_data_say_otherwise(small_sweep):
    # Swap the schemes' γ: the same tests must now reject claim 1.
    flipped = [dict(r, gamma=-r["gamma"]) for r in small_sweep]
    assert not any(c.holds for c in check_claims(flipped) if "b-cast" in c.claim)
    reversed_eta = [dict(r, eta=None if r["eta"] is None else -r["eta"]) for r in small_sweep]
    assert not any(c.holds for c in check_claims(reversed_eta) if "eta falls" in c.claim)


def test_summary_means_and_censoring():
    rows = [
        {
            "nodes": 5,
            "scheme": "ipkt",
            "ipkts": 1,
            "run": r,
            "gamma": g,
            "eta": e,
            "censored": e is None,
            "t_first": 1.0,
            "t90": None if e is None else 1.0 + e,
            "bytes": 500,
            "energy_j": 0.5,
        }
        for r, (g, e) in enumerate([(10.0, 4.0), (20.0, 6.0), (30.0, None)])
    ]
    (s,) = summarize(rows)
    assert s["gamma_mean"] == 20.0 and s["gamma_sd"] == 10.0
    assert s["eta_mean"] == 5.0 and math.isclose(s["eta_sd"], math.sqrt(2))
    assert s["censored"] == 1 and s["bytes_per_node"] == 100.0 and s["label"] == "iPkt-1"


def test_claim_lines_keep_their_columns_when_a_variant_lengthens_a_claim():
    from tartarus_py.analysis.stats import Claim, claim_lines

    claims = [
        Claim(20, "gamma(iPkt-1) < gamma(b-cast)", "Mann-Whitney, 1-sided", 0.05, False),
        Claim(
            20, "gamma(iPkt-1 conscientious) < gamma(b-cast)", "Mann-Whitney, 1-sided", 0.05, True
        ),
    ]
    lines = claim_lines(claims)
    assert len({line.index("Mann-Whitney") for line in lines}) == 1, lines
    assert lines[1].split("gamma(b-cast)")[1].startswith(" "), lines  # a space before the test
