"""How a zenoh run ends: quiesce, let frames in flight arrive, collect every report.

Every node confirms it sends no more; then frames in flight arrive (and are counted) before
the counters are asked for, so nothing is half-counted at the end of a run. Each wait asks
again every half second and goes past its deadline only while the nodes waited for are still
heard (work left, such as a queue to drain on a loaded machine), never past WORK_CAP times it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from tartarus_py.backends.zenoh.control import Collect, Quiesce

__all__ = ["WORK_CAP", "finish", "wait_for"]

WORK_CAP = 12  # quiesce and collect wait at most this many times their deadline for live nodes


def finish(run: Any, stop_s: float) -> None:
    """Quiesce `run` (a ZenohRun), drain, and collect its reports; nothing without a router."""
    if run.beats.router_lost:
        return
    with run.lock:
        run.slots.over = True  # no node comes back to a run that ends
    run._put(run.ctl_pub, Quiesce())
    wait_for(run, lambda i: i in run.state and run.state[i].quiesced, Quiesce(), stop_s)
    end = time.monotonic() + max(0.3, 3 * run.plan.period)
    while time.monotonic() < end:
        run._pump(min(0.02, max(0.0, end - time.monotonic())))
    run.book.collecting = True
    wait_for(run, run.book.settled, Collect(), 2 * stop_s)


def wait_for(run: Any, ready: Callable[[int], bool], ask: Any, seconds: float) -> None:
    """Ask every live node of `run` `ask` until `ready` holds for each (see the module)."""
    start, asked = time.monotonic(), 0.0
    while (at := time.monotonic()) < start + WORK_CAP * seconds:
        waiting = [i for i in range(run.n) if i not in run.dead and not ready(i)]
        if not waiting or (at > start + seconds and not run.beats.heard_all(waiting, at)):
            return
        if time.monotonic() - asked > 0.5:
            asked = time.monotonic()
            run._put(run.ctl_pub, ask)
        run._pump(0.02)
        run._check_nodes()
