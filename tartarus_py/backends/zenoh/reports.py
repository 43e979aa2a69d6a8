"""The nodes' final reports of a zenoh run, as the controller takes them, and the trace part a
node puts in its own (docs/zenoh.md, "Frames and identities").

A node reports once. The controller keeps a node's first report whose result passes the checks
(bounded JSON, then the experiment's schema: core/experiment.py `result_problem`); a refused
one is counted and, if no good one follows, named in the row's `incomplete`. A second report
of a node that differs from the first is a conflict (a node account in two hands): counted,
and neither report reaches the row, which is incomplete.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path
from typing import Any

import msgspec
import zenoh

from tartarus_py.backends.zenoh.control import Report
from tartarus_py.core.codec import MAX_FRAME
from tartarus_py.core.experiment import result_problem
from tartarus_py.core.record import NodeReport, node_report
from tartarus_py.core.trace import pack
from tartarus_py.results.store import atomic

__all__ = ["CONFLICT", "ReportBook", "send_report", "with_trace"]

CONFLICT = "two different reports"


class ReportBook:
    """The reports the controller has taken (`reports`) and why others were refused
    (`invalid`: node -> reason), refusals counted in `rejected`."""

    def __init__(self, experiment: Any, rejected: Counter[str]) -> None:
        self.experiment = experiment
        self.rejected = rejected
        self.reports: dict[int, NodeReport] = {}
        self.invalid: dict[int, str] = {}
        self.collecting = False  # set when the controller first asks for the reports
        self.answered: set[int] = set()

    def settled(self, node: int) -> bool:
        """Its report came when asked for, or never will count (a conflict is final): collect
        waits no more. A report before the asking (an honest node never sends one) is taken
        and checked, but does not settle its node: the honest one is still waited for."""
        return node in self.answered or self.invalid.get(node) == CONFLICT

    def take(self, node: int, report: NodeReport) -> None:
        if self.collecting:
            self.answered.add(node)
        self._take(node, report)

    def _take(self, node: int, report: NodeReport) -> None:
        if self.invalid.get(node) == CONFLICT:
            self.rejected["report-conflict"] += 1
            return
        problem = result_problem(self.experiment, node, report.result)
        if problem is not None:
            self.rejected["report-invalid"] += 1
            self.invalid.setdefault(node, problem)
            return
        kept = self.reports.get(node)
        if kept is None:
            self.reports[node] = report
            self.invalid.pop(node, None)  # a forgery refused before: counted, not the run's
        elif kept != report:  # asked again, an honest node sends the same report again
            # Which is the node's own is not known: neither reaches the row.
            self.rejected["report-conflict"] += 1
            self.invalid[node] = CONFLICT
            del self.reports[node]


def with_trace(report: NodeReport, recorder: Any, plane: Any) -> NodeReport:
    """`report` with the node's trace part, if it fits in what the report leaves of a control
    frame; a bigger one is left out (the controller lists the node as lost)."""
    trace = pack(recorder.part())
    room = MAX_FRAME - len(plane.seal("report", Report(report=report))) - 64
    if len(trace) <= room:
        return msgspec.structs.replace(report, trace=trace)
    return msgspec.structs.replace(report, rejected={**report.rejected, "trace-oversize": 1})


def send_report(driver: Any) -> None:
    """A node's report (NodeDriver `driver`), made once: asked again, the same report (a
    second, different one is a forgery), and with --out also its result.json."""
    if driver.reported is None:
        with driver.inbox.lock:
            dropped = Counter(driver.inbox.dropped)
        report = node_report(
            driver.node,
            driver.acc,
            undeliverable=driver.interp.undeliverable[driver.me],
            rejected=dict(driver.interp.rejected + driver.rejected + dropped),
            cpu_s=time.process_time() / driver.share,  # a packed node's share
            lag=driver.lag,
            cpu=driver.meter.parts(),
        )
        if driver.recorder is not None:
            report = with_trace(report, driver.recorder, driver.plane)
        driver.reported = report
        if driver.args.out:
            with atomic(Path(driver.args.out) / "result.json") as tmp:
                result = {"run": driver.keys.run, "node": driver.me, **report.result}
                tmp.write_text(json.dumps(result))
    driver.session.put(
        driver.keys.report(driver.me),
        driver.plane.seal("report", Report(report=driver.reported)),
        congestion_control=zenoh.CongestionControl.BLOCK,
    )
