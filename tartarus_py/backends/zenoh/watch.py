"""What a zenoh run shows observers: the controller's snapshots (docs/traces.md, "Watching").

Every WATCH_S the controller puts a `Snapshot` of the run on `tartarus/<run>/watch`: its
clock, phase, current topology, which nodes are solved, where each iPkt is, how many
messages the nodes have sent, the dead and the hung. It is JSON against this schema, so an
observer needs no key and no pickle; under --acl on only the controller may put there and
any account may listen (session.py, the node ACL), so an observer account can read the run
and never publish into it. `tartarus watch` serves them as a live page (cli/watch.py).
"""

from __future__ import annotations

from typing import Annotated, Any

import msgspec

__all__ = ["PHASES", "WATCH_S", "Snapshot", "decode", "snapshot"]

WATCH_S = 0.25  # a snapshot this often (4 a second)
PHASES = ("starting", "running", "ending", "done")
_Id = Annotated[int, msgspec.Meta(ge=0, le=2**31)]
_MAX = 1 << 20  # a snapshot bigger than this is not one of ours


class Snapshot(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A zenoh run at one moment (t in iterations)."""

    run: Annotated[str, msgspec.Meta(max_length=200)]
    label: Annotated[str, msgspec.Meta(max_length=200)]
    nodes: Annotated[int, msgspec.Meta(ge=1, le=10_000)]  # more is no page: each poll bounded
    cap: Annotated[int, msgspec.Meta(ge=0)]
    t: float
    phase: Annotated[str, msgspec.Meta(pattern="^(starting|running|ending|done)$")]
    epoch: Annotated[int, msgspec.Meta(ge=0)]
    adj: list[list[_Id]]
    solved: list[_Id]
    ipkts: list[tuple[_Id, _Id]]  # (iPkt id, the node hosting it)
    sends: Annotated[int, msgspec.Meta(ge=0)]  # transmissions of every node so far
    alive: list[_Id]
    dead: list[_Id]
    hung: list[_Id]


_decoder = msgspec.json.Decoder(Snapshot)


def snapshot(run: Any, now: float, phase: str) -> bytes:
    """The snapshot of `run` (a ZenohRun) at iteration `now`, encoded."""
    epoch = min(run.plan.clock.epoch_at(now), len(run.epochs) - 1) if run.epochs else 0
    state = run.state
    return msgspec.json.encode(
        Snapshot(
            run=run.run_id,
            label=run.plan.label,
            nodes=run.n,
            cap=run.plan.iterations,
            t=round(max(0.0, now), 3),
            phase=phase,
            epoch=epoch,
            adj=[list(a) for a in run.epochs[epoch].adj] if run.epochs else [],
            solved=sorted(i for i, st in state.items() if st.solved),
            ipkts=sorted((p, i) for i, st in state.items() if i not in run.dead for p in st.ipkts),
            sends=sum(st.sends for st in state.values()),
            alive=sorted(run.alive),
            dead=sorted(run.dead),
            hung=sorted(run.hung),
        )
    )


def decode(payload: bytes) -> Snapshot:
    """A snapshot from the network; ValueError for anything else."""
    if len(payload) > _MAX:
        raise ValueError("snapshot too big")
    try:
        snap = _decoder.decode(payload)
    except msgspec.DecodeError as exc:
        raise ValueError(str(exc)) from None
    ids = (*snap.solved, *(n for _, n in snap.ipkts), *snap.alive, *snap.dead, *snap.hung)
    if (
        len(snap.adj) not in (0, snap.nodes)
        or any(i >= snap.nodes for i in ids)
        or any(j >= snap.nodes for a in snap.adj for j in a)
    ):
        raise ValueError("snapshot names nodes outside its run")
    return snap
