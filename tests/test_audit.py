"""The reward audit (scenarios/audit.py, scenarios/policies.py, `tartarus audit`): in the world
learning runs train in, the paper's behaviour scores highest under each scenario's reward;
in the world before issue 20 it did not."""

import pytest
from conftest import cli

from tartarus_py.config import LearnParams
from tartarus_py.config.audit import AUDIT_CONDITIONS, AUDIT_POLICIES, AuditConfig
from tartarus_py.experiments.audit import run_audit
from tartarus_py.scenarios import audit
from tartarus_py.scenarios.policies import POLICIES


def test_the_configs_names_are_the_audits():
    assert AUDIT_POLICIES == tuple(POLICIES)
    assert {c for cs in AUDIT_CONDITIONS.values() for c in cs} == set(audit.CONDITIONS)


def _score(policy, condition, rewards):
    return audit.Score(
        policy,
        condition,
        {},
        sum(rewards) / len(rewards),
        0.0,
        tuple(rewards),
        {},
        0.0,
        0.0,
        0.0,
        0.0,
    )


def test_the_check_needs_the_margin_the_placements_and_no_ally_ahead():
    ok = [
        _score("carry", "s2", [2.5] * 10),
        _score("hold-cruise", "s2", [2.3] * 10),
        _score("phototaxis", "s2", [2.4] * 10),
    ]
    assert audit.check(ok, "s2").holds
    close = [_score("carry", "s2", [2.5] * 10), _score("hold-cruise", "s2", [2.45] * 10)]
    assert not audit.check(close, "s2").holds  # a lead of 0.05 < 0.1
    split = [_score("carry", "s2", [3.0] * 5 + [2.0] * 5), _score("cruise", "s2", [2.2] * 10)]
    c = audit.check(split, "s2")
    assert c.lead > 0.1 and c.wins == 5 and not c.holds  # wins in only 5 of 10 placements
    ally = [
        _score("carry", "s2", [2.5] * 10),
        _score("cruise", "s2", [1.0] * 10),
        _score("phototaxis", "s2", [2.6] * 10),
    ]
    assert not audit.check(ally, "s2").holds  # phototaxis alone would pay more than carrying


@pytest.mark.slow
def test_in_the_learning_world_the_papers_behaviour_scores_highest_everywhere():
    scores, checks = run_audit(AuditConfig(jobs=1))  # in this process: no worker left behind
    assert [c.condition for c in checks] == ["s1", "s2", "s3-on", "s3-off"]
    assert all(c.holds for c in checks), [c.line() for c in checks]
    by = {(s.condition, s.policy): s for s in scores}
    # and it does what its name says: carried pucks end near the light, phototaxis gets there
    assert by[("s2", "carry")].pucks_delivered >= 0.9 and by[("s2", "carry")].holding > 0.9
    assert by[("s1", "phototaxis")].near_light > 0.9 and by[("s1", "cruise")].terms["f_obs"] > 0.4


@pytest.mark.slow
def test_in_the_world_before_issue_20_it_did_not():
    """The flat light of before: a cruiser out-earns phototaxis in S1, and cruising with a
    puck is paid about as much as carrying it to the light in S2."""
    cfg = AuditConfig(scenario=("s1", "s2"), jobs=1, params=LearnParams(light_model="flat"))
    _, checks = run_audit(cfg)
    verdict = {c.condition: c.holds for c in checks}
    assert verdict == {"s1": False, "s2": False}, [c.line() for c in checks]


@pytest.mark.slow
@pytest.mark.parametrize(
    "args,named",
    [
        (["--scenario", "s4"], "--scenario"),
        (["--policy", "fly"], "--policy"),
        (["--lamp-height", "-1"], "--lamp-height"),
        (["--light-model", "laser"], "--light-model"),
        (["--placements", "0"], "--placements"),
    ],
)
def test_bad_input_is_one_line_and_status_2(args, named):
    proc = cli("audit", *args)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.count("\n") == 1 and named in err, err


@pytest.mark.slow
def test_the_command_prints_the_table_and_writes_its_csv(tmp_path):
    proc = cli(
        "audit",
        "--scenario",
        "s1",
        "--placements",
        "2",
        "--steps",
        "200",
        "--quiet",
        "--out",
        str(tmp_path),
    )
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "phototaxis" in out and "s1 " in out and "leads" in out
    lines = (tmp_path / "audit.csv").read_text().splitlines()
    assert lines[0].startswith("condition,policy,variant,reward") and len(lines) == 1 + 7
