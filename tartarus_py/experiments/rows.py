"""The one results-row builder, for every experiment and both backends (docs/results.md).

A row is: the run's identity (experiment fields), `backend`, every parameter, the experiment's
own measures, then the same communication and run fields for every experiment, all computed
here from the backend's `RunRecord`, and last the measurements of this execution (`MEASURED`),
which differ between two runs of the same seed and are left out when rows are compared.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from typing import Any

from tartarus_py._version import __version__
from tartarus_py.core.accounting import Accounting
from tartarus_py.core.record import RunRecord
from tartarus_py.ipm.host import max_hops

__all__ = ["MEASURED", "REFUSED_BOUND", "build_row", "comparable", "completeness", "lag_warning"]


MEASURED = (
    "started",
    "launch_s",
    "wall_s",
    "cpu_s_per_node",
    "cpu_us_per_iteration",
    "cpu_parts_us",
    "trace",
)
"""Fields that measure this execution (times, CPU), not the run: they vary between runs of the
same seed; a zenoh run's `run_id` also holds a random part. `trace` (where --trace wrote the
run's trace) is one of them: tracing a run changes nothing else in its row."""


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """The row without `MEASURED` fields: equal for equal seeds on the sim backend."""
    return {k: v for k, v in row.items() if k not in MEASURED}


def build_row(
    identity: dict[str, Any], params: Any, record: RunRecord, measures: dict[str, Any]
) -> dict[str, Any]:
    """The results row of one run. `params`: the run's parameter dataclass (RunParams,
    LearnParams); `measures`: what the experiment computes of its run."""
    n = record.nodes
    by_kind = {
        k: {"sends": 0, "receives": 0, "bytes_sent": 0, "bytes_received": 0} for k in record.kinds
    }
    rejected = Counter(record.rejected)
    evaluations = migrations = hellos = late = undeliverable = 0
    cpu = record.cpu_s
    for rep in record.reports.values():
        for k, (s, r, bs, br) in rep.by_kind.items():
            if k in by_kind:
                c = by_kind[k]
                c["sends"] += s
                c["receives"] += r
                c["bytes_sent"] += bs
                c["bytes_received"] += br
        rejected.update(rep.rejected)
        evaluations += rep.evaluations
        migrations += rep.migrations
        hellos += rep.hello_rounds
        late += rep.late_replies
        undeliverable += rep.undeliverable
        cpu += rep.cpu_s
    sends = sum(v["sends"] for v in by_kind.values())
    receives = sum(v["receives"] for v in by_kind.values())
    bytes_sent = sum(v["bytes_sent"] for v in by_kind.values())
    bytes_received = sum(v["bytes_received"] for v in by_kind.values())
    p = params
    return {
        **identity,
        "backend": record.backend,
        **dataclasses.asdict(p),
        **measures,
        "gamma": (sends + receives) / n,
        "sends": sends,
        "receives": receives,
        "bytes": bytes_sent,
        "bytes_received": bytes_received,
        "energy_j": Accounting.energy_j(
            bytes_sent, bytes_received, e_elec=p.e_elec, e_amp=p.e_amp, distance_m=p.distance_m
        ),
        "by_kind": by_kind,
        "end_time": round(record.end_time, 6),
        "evaluations": evaluations,
        "epochs": record.epochs,
        "migrations": migrations,
        "hello_rounds": hellos,
        "late_replies": late,
        "undeliverable": undeliverable,
        "rejected": dict(sorted(rejected.items())),
        "solved_final": record.solved_final,
        "dead_nodes": sorted(record.dead_nodes),
        "hung_nodes": sorted(record.hung_nodes),
        "hosts": record.hosts,
        "processes": record.processes,
        "ipkts_lost": record.ipkts_lost,
        "nodes_left": {str(k): v for k, v in sorted(record.nodes_left.items())},
        "rejoined": record.rejoined,
        "max_lag": round(max((r.lag for r in record.reports.values()), default=0.0), 3),
        "reports_missing": sorted(i for i in range(n) if i not in record.reports),
        **completeness(record, receives, rejected, p),
        "run_id": record.run_id,
        "version": __version__,
        "started": round(record.started, 3),
        "launch_s": round(record.launch_s, 4),
        "wall_s": round(record.wall_s, 4),
        "cpu_s_per_node": round(cpu / max(1, len(record.reports)), 6),
        **cpu_per_iteration(record, evaluations),
        "trace": None,  # with --trace, where the run's trace was written (docs/traces.md)
    }


def cpu_per_iteration(record: RunRecord, iterations: int) -> dict[str, Any]:
    """CPU microseconds per node-iteration while the run ran (start-up left out): sim, the
    process's; zenoh, every node process's from go, and by part (backends/zenoh/meter.py)."""
    per = 1e6 / max(1, iterations)
    if record.backend == "sim":
        return {"cpu_us_per_iteration": round(record.cpu_s * per, 2), "cpu_parts_us": {}}
    parts: dict[str, float] = {}
    for r in record.reports.values():
        for k, v in r.cpu.items():
            parts[k] = parts.get(k, 0.0) + v
    run = parts.pop("run", 0.0)
    return {
        "cpu_us_per_iteration": round(run * per, 2),
        "cpu_parts_us": {k: round(v * per, 2) for k, v in sorted(parts.items())},
    }


REFUSED_BOUND = 0.01
"""A run whose own frames were lost beyond this share of the frames that reached a node did
not run as planned (an overloaded machine refuses frames that arrive after their epoch)."""
LOST = ("epoch", "send-dropped", "queue-full")
"""Refusals of the run's own frames, lost to timing or a full queue. Forged or corrupt frames
(a bad MAC, schema or payload) are refused and counted too, but they are an attacker's, not
the run's: they do not make it incomplete. `not-a-neighbour` is one of those: a frame is
judged by the epoch it was sent in, which every node knows alike, so an honest sender never
earns it (none in any honest run on record); under the router's rules only the node it names
can have put it (docs/zenoh.md, "The insider")."""


def completeness(record: RunRecord, receives: int, rejected: Any, params: Any) -> dict[str, Any]:
    """`complete` and, if not, why (`incomplete`): the router was lost, a node died or never
    reported, iPkts were lost with it, the run's own frames were lost (LOST) beyond
    REFUSED_BOUND, or nodes fell more than a topology epoch behind the clock. Summaries and
    claims leave such runs out; resume makes them again."""
    refused = sum(rejected.get(k, 0) for k in LOST)
    n = record.nodes
    why = []
    if record.router_lost:
        why.append("router lost")
    if record.dead_nodes:
        hung = f" ({len(record.hung_nodes)} hung)" if record.hung_nodes else ""
        why.append(f"{len(record.dead_nodes)} dead nodes{hung}")
    missing = sum(1 for i in range(n) if i not in record.reports)
    if missing:
        why.append(f"{missing} reports missing")
    for back in record.rejoined[:5]:  # its first life's frames are in no report
        why.append(
            f"node {back['node']} left at {back['left_t']:.1f} and came back at "
            f"{back['back_t']:.1f} ({back['reason']})"
        )
    for node, reason in list(record.invalid_reports.items())[:5]:
        why.append(f"report of node {node} refused: {reason}")
    if not missing and not record.rejoined:  # frames a report does not hold, uncounted
        why += counter_problems(record)[:5]
        why += hop_problems(record, getattr(params, "iterations", 0))
    if record.ipkts_lost:
        why.append(f"{record.ipkts_lost} iPkts lost")
    why += twice_held(record)[:5]
    if refused > REFUSED_BOUND * max(receives + refused, 1):
        why.append(f"{refused} frames lost of {receives + refused}")
    lag = max((r.lag for r in record.reports.values()), default=0.0)
    if lag > getattr(params, "rewire_every", float("inf")):
        why.append(f"nodes {lag:.0f} iterations behind the clock")
    return {"complete": not why, "incomplete": why}


def twice_held(record: RunRecord) -> list[str]:
    """iPkts held by two nodes at the end of a run: not conserved (a host refuses an id it
    holds, so only a fork or a forgery by a compromised node makes a second copy)."""
    where: dict[int, list[int]] = {}
    for node, ids in sorted(record.ipkts_held.items()):
        for k in ids:
            where.setdefault(k, []).append(node)
    return [
        f"iPkt {k} held by nodes {nodes}: not conserved"
        for k, nodes in sorted(where.items())
        if len(nodes) > 1
    ]


def hop_problems(record: RunRecord, iterations: int) -> list[str]:
    """Migrations that the iPkts' hops cannot account for. Each migration adds one hop to the
    iPkt it moves, so the iPkts held at the end carry at most every migration, and the rest
    were made by iPkts no longer held (on their way, or refused), each at most `max_hops`."""
    reports = record.reports.values()
    moved = sum(r.migrations for r in reports)
    hops = sum(r.hops_held for r in reports)
    launched = sum(r.ipkts_launched for r in reports)
    held = sum(r.ipkts_held for r in reports)
    if held > launched:
        return [f"{held} iPkts held of {launched} launched: not conserved"]
    away = (launched - held) * max_hops(iterations)
    if not hops <= moved <= hops + away:
        return [
            f"{moved} migrations against {hops} hops of the {held} iPkts held "
            f"({launched - held} away): not conserved"
        ]
    return []


def counter_problems(record: RunRecord) -> list[str]:
    """Self-reported counters that cannot both be true: a node received more frames (or bytes)
    of a kind than every other node together sent. Each send counts at most one receive at
    each receiver (core/accounting.py), so on an honest run this never happens; a node that
    inflates its counters, or frames signed by a node that did not count them, are named."""
    out = []
    for kind in record.kinds:
        counts = {i: r.by_kind.get(kind, (0, 0, 0, 0)) for i, r in record.reports.items()}
        sent = sum(c[0] for c in counts.values())
        sent_b = sum(c[2] for c in counts.values())
        for i, c in sorted(counts.items()):
            if c[1] > sent - c[0] or c[3] > sent_b - c[2]:
                out.append(
                    f"node {i} counts more {kind} received than the others sent (its count, "
                    "or a sender's, is false)"
                )
    return out


def lag_warning(rows: list[dict[str, Any]]) -> str | None:
    """A line for the user when some node fell more than a topology epoch behind the run's
    clock (a moment's hiccup is caught up; an epoch missed changes what sharing does)."""
    late = [r for r in rows if r.get("max_lag", 0.0) > r.get("rewire_every", 5.0)]
    if not late:
        return None
    worst = max(late, key=lambda r: r["max_lag"])
    return (
        f"warning: in {len(late)} of {len(rows)} runs nodes fell behind the clock (up to "
        f"{worst['max_lag']:.0f} iterations at --period {worst['period']:g}): this machine "
        "cannot run them that fast, so their iterations are farther apart than the "
        'topology\'s; give a longer --period (docs/zenoh.md, "A machine too small")'
    )
