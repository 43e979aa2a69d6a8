"""Lineage (docs/interpretations.md, "Lineage and the no-sharing control"): where each node's
solution came from, η through sharing (tartarus_py/results/metrics.py), and the `none` scheme."""

import math

import numpy as np
from conftest import spec
from harness import TASK, WIRE, learner, solved_weights
from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.agents.es import OnlineES
from tartarus_py.agents.social import Lineage, fingerprint
from tartarus_py.analysis.stats import check_claims, group_rows, summarize
from tartarus_py.backends.sim import SimBackend
from tartarus_py.config import SweepConfig
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.experiments.orgate.runs import LINEAGE_KEYS, orgate_row, plan, run_one
from tartarus_py.experiments.rows import comparable
from tartarus_py.ipm.ipkt import Payload
from tartarus_py.results.metrics import convergence, families_of, lineage


def curve_of(logs, n):
    """The fraction-solved curve the same logs describe (what a backend records)."""
    held, count, curve = set(), 0, [[0.0, 0]]
    records = [(r[0], i, k, r[1]) for i, log in logs.items() for k, r in enumerate(log)]
    for t, node, _, fp in sorted(records, key=lambda r: r[:3]):
        before = node in held
        held.discard(node) if fp is None else held.add(node)
        if (node in held) != before:
            count += 1 if fp is not None else -1
            curve.append([t, count])
    return curve


# --- the analysis, on hand-made logs -------------------------------------------------------


def test_a_family_spread_by_sharing_converges():
    logs = {0: [[1.0, "a", None, "own"]]}
    logs |= {i: [[1.0 + i, "a", None, "shared"]] for i in range(1, 10)}
    m = lineage(logs, 10)
    assert m["t90_lineage"] == 9.0 and m["eta_lineage"] == 8.0 and not m["censored_lineage"]
    assert m["families"] == 1 and m["largest_family"] == 10 and m["solved_by_sharing"] == 9
    assert convergence(curve_of(logs, 10), 10)["eta"] == m["eta_lineage"]


def test_independent_solutions_do_not_converge_though_plain_eta_is_finite():
    """The check shown failing: every node solved on its own, so η is finite but the lineage
    measure, which asks for convergence to one solution through sharing, is censored."""
    logs = {i: [[1.0 + i, f"own{i}", None, "own"]] for i in range(10)}
    plain = convergence(curve_of(logs, 10), 10)
    m = lineage(logs, 10, t_first=plain["t_first"])
    assert plain["eta"] == 8.0 and not plain["censored"]
    assert m["censored_lineage"] and m["eta_lineage"] is None and m["t90_lineage"] is None
    assert m["families"] == 10 and m["largest_family"] == 1 and m["solved_by_sharing"] == 0


def test_an_own_mutant_of_a_received_solution_stays_in_the_senders_family():
    logs = {
        0: [[1.0, "a", None, "own"]],
        1: [[2.0, "a", None, "shared"], [3.0, "b", "a", "own"]],  # improves what it received
        2: [[4.0, "b", None, "shared"]],
        3: [[1.5, "z", None, "own"], [5.0, "b", "z", "shared"]],  # gives up its own for "b"
    }
    fam = families_of(logs)
    assert fam["a"] == fam["b"] == (1.0, 0) and fam["z"] == (1.5, 3)
    m = lineage(logs, 4, share=1.0)
    assert m["t90_lineage"] == 5.0 and m["eta_lineage"] == 4.0 and m["families"] == 1
    assert m["solved_by_sharing"] == 2  # nodes 1 and 2; node 3 first solved on its own


def test_an_own_mutant_of_a_non_solution_founds_a_family():
    logs = {0: [[1.0, "a", None, "own"]], 1: [[2.0, "a", None, "shared"], [3.0, None, "a", "own"]]}
    logs[1].append([4.0, "c", None, "own"])  # lost it, then found one of its own
    fam = families_of(logs)
    assert fam["c"] == (4.0, 1) != fam["a"]
    m = lineage(logs, 2, share=1.0)
    assert m["t90_lineage"] == 2.0 and m["families"] == 2 and m["largest_family"] == 1


def test_a_lost_solution_leaves_its_family():
    logs = {0: [[1.0, "a", None, "own"]], 1: [[2.0, "a", None, "shared"], [3.0, None, "a", "own"]]}
    m = lineage(logs, 2, share=1.0)
    assert m["t90_lineage"] == 2.0 and m["families"] == 1 and m["largest_family"] == 1
    logs[1][0][0] = 3.0  # gained and lost at one time: never held by both
    logs[1][1][0] = 3.0
    assert lineage(logs, 2, share=1.0)["censored_lineage"]


def test_no_logs_no_convergence():
    m = lineage({}, 5)
    assert m["censored_lineage"] and m["families"] == 0 and m["solved_by_sharing"] == 0


_fps = st.sampled_from(["a", "b", "c", "d", None])


@given(
    st.dictionaries(
        st.integers(0, 7),
        st.lists(st.tuples(st.integers(0, 30), _fps, st.sampled_from(["own", "shared"]))),
    )
)
def test_lineage_never_converges_before_the_curve(raw):
    logs = {}
    for node, recs in raw.items():
        log, held = [], None
        for t, fp, via in sorted(recs, key=lambda r: r[0]):
            if fp != held:
                log.append([float(t), fp, held, via])
                held = fp
        logs[node] = log
    plain = convergence(curve_of(logs, 8), 8)
    m = lineage(logs, 8, t_first=plain["t_first"])
    if not m["censored_lineage"]:
        assert not plain["censored"] and m["t90_lineage"] >= plain["t90"]
        assert m["eta_lineage"] >= plain["eta"]
    holding = sum(1 for log in logs.values() if log and log[-1][1] is not None)
    assert m["largest_family"] <= holding and m["families"] <= holding


# --- the learner's log ----------------------------------------------------------------------


def test_fingerprints_survive_the_wire():
    w = np.random.default_rng(0).normal(size=13)
    codec = WIRE.codec(b"k" * 32)
    msg = codec.decode(codec.encode(1, Controller(payload=Payload(weights=w.tolist(), fitness=1))))
    got = np.asarray(msg.msg.payload.weights, dtype=float)
    assert fingerprint(got) == fingerprint(w) != fingerprint(w + 1e-15)


def test_the_learner_logs_a_received_solution_and_its_own_improvements():
    lrn = learner(5, p_reeval=0.0)
    good = solved_weights()
    assert not lrn.es.solved and lrn.lineage.log == []
    lrn.offer(good, TASK.evaluate(good)[0])
    for t in range(1, 200):
        lrn.step()
        lrn.lineage.stamp(float(t), lrn.es)
    log = lrn.lineage.log
    assert log[0] == [2.0, fingerprint(good), None, "shared"]
    assert all(r[3] == "own" and r[2] == p[1] for p, r in zip(log, log[1:], strict=False))
    assert log[-1][1] == (fingerprint(lrn.es.champion) if lrn.es.solved else None)


def test_a_solution_lost_to_a_fitter_non_solution_is_logged():
    good = solved_weights()
    f, _ = TASK.evaluate(good)
    es = OnlineES(good, f - 0.01, True, 1.0, 0.01, 4.0, 4.0)  # solved, as re-evaluated lower
    lin = Lineage(es)
    assert lin.log == [[0.0, fingerprint(good), None, "own"]]
    assert es.tell(np.zeros(13), f, False, mutant=True)
    lin.changed("own")
    lin.stamp(3.0, es)
    assert lin.log[-1] == [3.0, None, fingerprint(good), "own"] and lin.held is None


def test_the_log_is_bounded_and_counts_what_it_drops():
    es = OnlineES(solved_weights(), 4.0, True, 1.0, 0.01, 4.0, 4.0)
    lin = Lineage(es, cap=3)
    for t in range(5):
        es.champion = es.champion + 1e-9
        lin.changed("own")
        lin.stamp(float(t), es)
    assert len(lin.log) == 3 and lin.dropped == 3


# --- runs -------------------------------------------------------------------------------------


def _record(s):
    return SimBackend(OrGateSharing(s)).run()


def test_sharing_runs_converge_through_sharing_and_the_control_does_not():
    for r in range(3):
        bc = spec(nodes=16, scheme="bcast", run=r, iterations=300, until="cap")
        rec = _record(bc)
        row = orgate_row(bc, rec)
        assert row["eta_lineage"] is not None and row["eta_lineage"] >= row["eta"]
        assert row["solved_by_sharing"] > 0 and row["lineage_dropped"] == 0
        logs = {i: rep.result["lineage"] for i, rep in rec.reports.items()}
        assert curve_of(logs, 16) == rec.curve  # the logs see every change the backend saw
        alone = run_one(spec(nodes=16, scheme="none", run=r, iterations=300, until="cap"))
        assert alone["solved_by_sharing"] == 0 and alone["gamma"] == 0
        assert alone["families"] == alone["solved_final"] and alone["ipkts"] == 0
    ipkt = run_one(spec(nodes=16, scheme="ipkt", ipkts=2, iterations=300, until="cap"))
    assert ipkt["solved_by_sharing"] > 0


def test_same_seed_same_lineage():
    for scheme in ("bcast", "none"):
        a = run_one(spec(nodes=12, scheme=scheme, iterations=150, until="cap"))
        b = run_one(spec(nodes=12, scheme=scheme, iterations=150, until="cap"))
        assert comparable(a) == comparable(b)
        assert all(k in a for k in LINEAGE_KEYS)


def test_a_learner_without_lineage_gives_null_lineage_measures():
    class Bare:
        """A learner that keeps no lineage (docs/extending.md's contract, and no more)."""

        def __init__(self, lrn):
            self.lrn, self.es = lrn, lrn.es
            self.receive, self.offer = lrn.receive, lrn.offer

        evaluations = property(lambda self: self.lrn.evaluations)

        def step(self):
            self.lrn.step()
            self.es = self.lrn.es

    class Plain(OrGateSharing):
        name = "plain-learner"

        def learner(self, rng, task, *, social):
            return Bare(super().learner(rng, task, social=social))

    row = run_one(spec(nodes=6, scheme="bcast", iterations=20, until="cap"), experiment=Plain)
    assert all(row[k] is None for k in LINEAGE_KEYS)
    assert summarize([row])[0]["censored_lineage"] is None


def test_the_control_is_a_scheme_apart_and_the_default_sweep_does_not_run_it():
    assert SweepConfig().schemes == ("bcast", "ipkt")
    specs = plan(SweepConfig(nodes=(10,), schemes=("bcast", "ipkt", "none"), runs=2))
    assert [(s.scheme, s.ipkts) for s in specs if s.run == 0] == [
        ("bcast", 0),
        ("ipkt", 1),
        ("ipkt", 2),
        ("none", 0),
    ]


def test_summaries_and_claims_with_the_control():
    def row(scheme, x, r, gamma, eta):
        return {
            "nodes": 10,
            "scheme": scheme,
            "ipkts": x,
            "run": r,
            "gamma": gamma,
            "eta": eta,
            "censored": False,
            "t_first": 1.0,
            "t90": 1.0 + eta,
            "bytes": 100 * gamma,
            "energy_j": 0.0,
            "t90_lineage": 2.0 + eta,
            "eta_lineage": 1.0 + eta,
            "censored_lineage": False,
            "families": 1,
            "solved_by_sharing": 0 if scheme == "none" else 5,
        }

    shared = [row("bcast", 0, r, 50.0 + r, 10.0 + r) for r in range(5)]
    shared += [row("ipkt", x, r, 5.0 * x + r, 30.0 - 5 * x + r) for x in (1, 2) for r in range(5)]
    control = [row("none", 0, r, 0.0, 80.0 + r) for r in range(5)]
    assert [c.line() for c in check_claims(shared + control)] == [
        c.line() for c in check_claims(shared)
    ]
    assert [k[1] for k in group_rows(control + shared)] == ["bcast", "none", "ipkt", "ipkt"]
    summary = summarize(control + shared)
    assert [s["label"] for s in summary] == ["b-cast", "no sharing", "iPkt-1", "iPkt-2"]
    s = summary[1]
    assert s["eta_lineage_mean"] == 83.0 and s["t90_mean"] == 83.0 and s["eta_mean"] == 82.0
    assert s["solved_by_sharing_mean"] == 0 and math.isclose(
        summary[0]["eta_lineage_sd"], math.sqrt(2.5)
    )
