"""What a backend gives back from a run: the same record whichever backend ran it.

`NodeReport` is one node's final counters and result; a zenoh node sends exactly this (inside
a signed control frame), the sim backend builds it in place. `RunRecord` adds what the driver
saw: the solved curve, the end of the run, the topology epochs, dead nodes. The results row is
built from a record by one function (`tartarus_py.experiments.rows`), so rows of both backends
have the same keys with the same meanings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Any

import msgspec

from tartarus_py.core.accounting import Accounting
from tartarus_py.core.node import NodeLogic
from tartarus_py.core.trace import RunTrace

__all__ = ["NodeReport", "RunRecord", "node_report", "solved_curve"]

_Count = Annotated[int, msgspec.Meta(ge=0, le=2**53)]  # exact in JSON
_Seconds = Annotated[float, msgspec.Meta(ge=0, le=2.0**40)]  # finite: NaN fails ge
_Reason = Annotated[str, msgspec.Meta(max_length=64)]


class NodeReport(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """One node's final counters: per kind [sends, receives, bytes_sent, bytes_received]."""

    node: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    by_kind: Annotated[
        dict[_Reason, Annotated[list[_Count], msgspec.Meta(min_length=4, max_length=4)]],
        msgspec.Meta(max_length=64),
    ]
    evaluations: _Count
    migrations: _Count
    hello_rounds: _Count
    undeliverable: _Count
    rejected: Annotated[dict[_Reason, _Count], msgspec.Meta(max_length=256)]
    cpu_s: _Seconds = 0.0  # the node process's CPU time (zenoh)
    result: dict[str, Any] = {}  # the experiment's record of the node (JSON-like)
    lag: _Seconds = 0.0  # most iterations behind its schedule
    # CPU seconds from go by part (zenoh: backends/zenoh/meter.py): 'run', 'zenoh-threads', ...
    cpu: Annotated[dict[_Reason, _Seconds], msgspec.Meta(max_length=16)] = {}
    # With --trace on zenoh: the node's trace part, packed (core/trace.py; b"": none)
    trace: Annotated[bytes, msgspec.Meta(max_length=1 << 20)] = b""
    # Its iPkt ledger (ipm/host.py, `ledger`): launched here, held at the end, their hops
    ipkts_launched: _Count = 0
    ipkts_held: _Count = 0
    hops_held: _Count = 0
    late_replies: _Count = 0  # hello replies that came after their round closed (ipm/host.py)


def node_report(
    node: NodeLogic,
    acc: Accounting,
    *,
    undeliverable: int,
    rejected: dict[str, int] | None = None,
    cpu_s: float = 0.0,
    lag: float = 0.0,
    cpu: dict[str, float] | None = None,
    trace: bytes = b"",
) -> NodeReport:
    """The report of `node` from its driver's accounting; `rejected` adds what the driver
    refused on its behalf (frames that failed to decode at it)."""
    refused = dict(node.rejected)
    for k, v in (rejected or {}).items():
        refused[k] = refused.get(k, 0) + v
    c = node.counters()
    return NodeReport(
        node=node.id,
        by_kind=acc.node_counts(node.id),
        evaluations=c["evaluations"],
        migrations=c["migrations"],
        hello_rounds=c["hello_rounds"],
        undeliverable=undeliverable,
        rejected=refused,
        cpu_s=cpu_s,
        result=node.result(),
        lag=lag,
        cpu=cpu or {},
        trace=trace,
        ipkts_launched=c.get("ipkts_launched", 0),
        ipkts_held=c.get("ipkts_held", 0),
        hops_held=c.get("hops_held", 0),
        late_replies=c.get("late_replies", 0),
    )


@dataclass
class RunRecord:
    """A finished run as its backend saw it. Times are in iterations of the run's clock."""

    backend: str  # 'sim' or 'zenoh'
    nodes: int
    kinds: tuple[str, ...]  # the accounting kinds of the experiment's wire
    reports: dict[int, NodeReport]  # by node id; a dead node's is missing
    curve: list[list[float]]  # [t, nodes solved] at each change, from t = 0
    end_time: float  # when the run was quiesced (or its last node finished)
    epochs: int  # topology epochs after the first
    solved_final: int
    rejected: dict[str, int] = field(default_factory=dict)  # refused by the driver itself
    dead_nodes: list[int] = field(default_factory=list)
    hung_nodes: list[int] = field(default_factory=list)  # alive but silent: evicted (zenoh)
    # node -> why its report was refused (zenoh: a result off its schema, two different reports)
    invalid_reports: dict[int, str] = field(default_factory=dict)
    # node -> the ids of the iPkts it held at the end (zenoh: its last status); an id held
    # twice was not conserved (a compromised node forked or forged it)
    ipkts_held: dict[int, list[int]] = field(default_factory=dict)
    hosts: dict[str, list[int]] = field(default_factory=dict)  # host agent -> its nodes (zenoh)
    processes: int = 0  # node OS processes (zenoh; packed: fewer than nodes); 0 in sim
    router_lost: bool = False  # the controller lost its router for good: the run was cut short
    ipkts_lost: int = 0  # iPkts held by nodes that died
    nodes_left: dict[int, str] = field(default_factory=dict)  # dead node -> why it left (zenoh)
    # nodes that died and came back under way: {node, left_t, back_t, reason} (zenoh)
    rejoined: list[dict[str, Any]] = field(default_factory=list)
    run_id: str = ""  # its id in zenoh key expressions ('' in sim)
    started: float = 0.0  # wall clock (Unix time) when it started iterating
    launch_s: float = 0.0  # seconds to build (sim) or start (zenoh) every node
    wall_s: float = 0.0  # seconds, start to finish
    cpu_s: float = 0.0  # CPU seconds of every node together
    trace: RunTrace | None = None  # with --trace: the run's events (core/trace.py)


def solved_curve(events: list[tuple[float, int, bool]], nodes: int) -> list[list[float]]:
    """[t, nodes solved] at each change, from (t, node, solved) events in any order."""
    solved = dict.fromkeys(range(nodes), False)
    curve: list[list[float]] = [[0.0, 0]]
    for t, node, s in sorted(events):
        if solved[node] != s:
            solved[node] = s
            count = sum(solved.values())
            if t == curve[-1][0]:
                curve[-1][1] = count
            else:
                curve.append([t, count])
    return curve
