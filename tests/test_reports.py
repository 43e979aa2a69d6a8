"""backends/zenoh/reports.py and the checks a report meets before a row is built from it:
honest results of every experiment pass, a forged one is refused and named, counters that
cannot both be true make the row incomplete."""

import dataclasses
from collections import Counter

import msgspec
import pytest
from conftest import spec

from tartarus_py.backends.sim import SimBackend
from tartarus_py.backends.zenoh.reports import ReportBook
from tartarus_py.config import LearnParams
from tartarus_py.core.experiment import result_problem
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.robots.experiment import LearningRobots, LearnSpec, resolve
from tartarus_py.experiments.rows import completeness, counter_problems, hop_problems, twice_held


def _orgate(scheme="ipkt"):
    exp = OrGateSharing(spec(nodes=8, scheme=scheme, ipkts=2, until="cap", iterations=60))
    return exp, SimBackend(exp).run()


def _robots(scenario, controller="immune", sharing="bcast"):
    p = LearnParams(scenario=scenario, robots=3, sharing=sharing, iterations=30, test_steps=60)
    p = resolve(p, controller)
    exp = LearningRobots(LearnSpec.make(p, controller))
    return exp, SimBackend(exp).run()


@pytest.mark.parametrize("scheme", ["bcast", "ipkt"])
def test_honest_orgate_results_pass(scheme):
    exp, record = _orgate(scheme)
    assert all(result_problem(exp, i, r.result) is None for i, r in record.reports.items())
    assert counter_problems(record) == []


@pytest.mark.parametrize(
    "scenario, controller, sharing",
    [("s1", "immune", "bcast"), ("s2", "single", "none"), ("s3", "immune", "ipkt")],
)
def test_honest_robot_results_pass(scenario, controller, sharing):
    exp, record = _robots(scenario, controller, sharing)
    assert all(result_problem(exp, i, r.result) is None for i, r in record.reports.items())
    assert counter_problems(record) == []


def test_forged_results_are_refused_with_a_reason():
    exp, record = _robots("s1")
    good = record.reports[1].result
    deep: object = 0
    for _ in range(3000):
        deep = {"x": deep}
    detail = good["robot"]
    forged = {
        "nested": {**good, "robot": {**detail, "test": deep}},
        "wrong type": {**good, "robot": {**detail, "antibodies": "many"}},
        "another robot": {**good, "robot": {**detail, "robot": 2}},
        "count off": {**good, "robot": {**detail, "antibodies": detail["antibodies"] + 1}},
        "NaN": {**good, "robot": {**detail, "curve": [float("nan")]}},
        "missing": {"events": []},
    }
    for what, result in forged.items():
        assert result_problem(exp, 1, result) is not None, what
    exp, record = _orgate()
    good = record.reports[0].result
    assert result_problem(exp, 0, {**good, "lineage_dropped": "x"}) is not None
    assert result_problem(exp, 0, {**good, "lineage": [[0.0, "zz", None, "own"]]}) is not None


def test_the_book_keeps_the_first_good_report_and_names_a_conflict():
    exp, record = _orgate()
    rep = record.reports[0]
    bad = msgspec.structs.replace(rep, result={"lineage_dropped": "x"})
    rejected: Counter[str] = Counter()
    book = ReportBook(exp, rejected)
    book.take(0, bad)
    assert 0 not in book.reports and "lineage_dropped" in book.invalid[0]
    assert not book.settled(0)  # an honest report may still come: collect waits for it
    book.collecting = True  # the controller asks from here on
    book.take(0, rep)  # the honest one after a forgery: taken, the forgery only counted
    book.take(0, rep)  # asked twice, the same report twice
    assert book.reports[0] is rep and book.invalid == {} and rejected["report-invalid"] == 1
    book.take(0, msgspec.structs.replace(rep, evaluations=rep.evaluations + 1))
    assert book.invalid == {0: "two different reports"} and rejected["report-conflict"] == 1
    assert 0 not in book.reports  # neither reaches the row
    assert book.settled(0)  # and collect does not wait for a report that can never count
    book.take(0, rep)
    assert 0 not in book.reports and rejected["report-conflict"] == 2


def test_inflated_counters_make_the_row_incomplete_and_name_the_node():
    exp, record = _orgate("bcast")
    assert completeness(record, 0, {}, exp.run_spec.params)["complete"]
    rep = record.reports[3]
    kind = next(k for k, c in rep.by_kind.items() if c[0])
    inflated = {**rep.by_kind, kind: [rep.by_kind[kind][0], 4 * 10**12, *rep.by_kind[kind][2:]]}
    record.reports[3] = msgspec.structs.replace(rep, by_kind=inflated)
    c = completeness(record, 0, {}, exp.run_spec.params)
    assert not c["complete"]
    why = f"node 3 counts more {kind} received than the others sent (its count, or a sender's, "
    why += "is false)"
    assert c["incomplete"] == [why]
    named = dataclasses.replace(record, invalid_reports={5: "two different reports"})
    assert (
        "report of node 5 refused: two different reports"
        in completeness(named, 0, {}, exp.run_spec.params)["incomplete"]
    )


def test_an_ipkt_held_twice_at_the_end_makes_the_row_incomplete():
    exp, record = _orgate("ipkt")
    assert record.ipkts_held and twice_held(record) == []  # an honest run conserves them
    held = sorted(k for ids in record.ipkts_held.values() for k in ids)
    assert held == sorted(set(held))
    k = held[0]
    other = next(i for i in range(8) if k not in record.ipkts_held.get(i, []))
    forked = dataclasses.replace(record, ipkts_held={**record.ipkts_held, other: [k]})
    why = completeness(forked, 0, {}, exp.run_spec.params)["incomplete"]
    assert any(w.startswith(f"iPkt {k} held by nodes") and "not conserved" in w for w in why)


@pytest.mark.parametrize("make", [lambda: _orgate("ipkt"), lambda: _robots("s3", "immune", "ipkt")])
def test_migrations_the_hops_cannot_account_for_make_the_row_incomplete(make):
    exp, record = make()
    params = exp.run_spec.params
    reports = record.reports.values()
    moved, hops = sum(r.migrations for r in reports), sum(r.hops_held for r in reports)
    launched, held = sum(r.ipkts_launched for r in reports), sum(r.ipkts_held for r in reports)
    assert moved > 0 and launched > 0 and held == launched  # every iPkt home at the end
    assert moved == hops and hop_problems(record, params.iterations) == []

    def forged(node: int, **changes):
        rep = msgspec.structs.replace(record.reports[node], **changes)
        return dataclasses.replace(record, reports={**record.reports, node: rep})

    # One migration more than the hops, by one node: named by the sum, incomplete.
    more = forged(2, migrations=record.reports[2].migrations + 1)
    why = completeness(more, 0, {}, params)["incomplete"]
    assert any("migrations against" in w and "not conserved" in w for w in why), why
    # An iPkt made up at the end, or hops that no migration made.
    extra = forged(2, ipkts_held=record.reports[2].ipkts_held + 1)
    assert hop_problems(extra, params.iterations) == [
        f"{held + 1} iPkts held of {launched} launched: not conserved"
    ]
    assert hop_problems(forged(2, hops_held=record.reports[2].hops_held + 5), 60) != []
