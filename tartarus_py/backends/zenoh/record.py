"""What a finished zenoh run gives back: its RunRecord, built from the controller's state,
and with --trace the run's trace (docs/traces.md, "On zenoh").

With --trace the signed spec asks every node to record its own sends, receives, iPkt hops and
robot steps (core/trace.py); each sends them packed in its final report. The controller adds
what it saw itself: the topology epochs it published and the solved changes of the nodes'
statuses. A part that does not unpack, or never came (a dead node), is counted and its node
listed as `lost` in the trace: the rest of the run's trace is kept.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from typing import Any

import msgspec

from tartarus_py.core.clock import RunClock
from tartarus_py.core.record import NodeReport, RunRecord, solved_curve
from tartarus_py.core.trace import Recorder, RunTrace, merge, out_of_range, unpack

__all__ = ["run_record", "run_trace"]

_OWN = ("send_src", "recv_node", "hop_src", "pose_node", "puck_node")


def run_record(run: Any, end_t: float, launch_s: float, wall_s: float) -> RunRecord:
    """The record of `run` (a ZenohRun that ended at iteration `end_t`)."""
    kinds = run.experiment.wire.kinds
    clock = run.plan.clock
    trace = (
        run_trace(run.n, kinds, run.reports, run.epochs, run.events, clock, end_t, run.rejected)
        if run.record
        else None
    )  # first: a part it refuses is counted in `rejected`
    return RunRecord(
        backend="zenoh",
        nodes=run.n,
        kinds=kinds,
        reports=dict(sorted(run.reports.items())),
        curve=solved_curve(run.events, run.n),
        end_time=end_t,
        # The epochs the run's clock reached (more were published ahead of it).
        epochs=min(len(run.epochs) - 1, clock.epoch_at(end_t)),
        solved_final=sum(1 for st in run.state.values() if st.solved),
        rejected=dict(run.rejected),
        dead_nodes=sorted(run.dead),
        hung_nodes=sorted(run.hung),
        invalid_reports=dict(sorted(run.invalid.items())),
        ipkts_held=run.lives.held(run.state),
        hosts=run.placed,
        processes=len(run.processes)
        + sum(-(-len(ns) // run.l.z.nodes_per_process) for ns in run.placed.values()),
        router_lost=run.beats.router_lost,
        ipkts_lost=run.lives.ipkts_lost,
        nodes_left=dict(sorted(run.lives.left.items())),
        rejoined=list(run.lives.rejoined),
        run_id=run.run_id,
        started=run.t0 or 0.0,
        launch_s=launch_s,
        wall_s=wall_s,
        trace=trace,
    )


def run_trace(
    n: int,
    kinds: tuple[str, ...],
    reports: Mapping[int, NodeReport],
    epochs: Mapping[int, Any],
    events: list[tuple[float, int, bool]],
    clock: RunClock,
    end_t: float,
    rejected: Counter[str],
) -> RunTrace:
    """The trace of a finished run: `epochs` (number -> Epoch) up to the one `end_t` is in,
    `events` the (t, node, solved) of every status; refusals counted in `rejected`."""
    mine = Recorder(kinds)
    solved = [False] * n
    for t, node, s in sorted(events):  # every status: the changes are the solved events
        if solved[node] != s:
            solved[node] = s
            mine.solved(t, node, s)
    last = min(len(epochs) - 1, clock.epoch_at(end_t))
    for e in range(last + 1):
        mine.epoch(clock.start_of(e), [tuple(a) for a in epochs[e].adj])
    parts, lost = [mine.part()], []
    for i in range(n):
        rep = reports.get(i)
        if rep is None or not rep.trace:
            lost.append(i)
            continue
        try:
            part = unpack(rep.trace)
            # A node records only its own events (never solved ones: those are the
            # controller's), each in range: anything else is a forged part.
            if any(v != i for c in _OWN for v in getattr(part, c)) or part.solved_t:
                raise ValueError("a part holds another node's events")
            if out_of_range(msgspec.structs.asdict(part), n, len(kinds)):
                raise ValueError("a part holds a value out of range")
        except ValueError:
            rejected["trace-part"] += 1
            lost.append(i)
            continue
        parts.append(part)
    return RunTrace(merge(parts), mine.epochs, lost)
