"""Benchmark of a hung node (issue 11, point 4): how long one SIGSTOPped subscriber holds up a
healthy one, with zenoh's default wait before closing a blocked link (5 s) and with ours
(session.py, WAIT_CLOSE_US), measured in the same command.

A router (this process), a publisher process putting 2 KB frames with BLOCK congestion control
as nodes do, and two subscriber processes on its key: after a second one of them is
SIGSTOPped. The healthy one reports the longest gap between two frames it received.
Run: .venv/bin/python bench/bench_hung.py
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time

KEY = "bench/hung/frames"
RUN_S = 8.0


def _subscriber(endpoint: str, wait_close_us: int, report, ready) -> None:
    from tartarus_py.backends.zenoh import session
    from tartarus_py.backends.zenoh.session import client_config, direct, open_session
    from tartarus_py.config import ZenohSettings

    session.WAIT_CLOSE_US = wait_close_us  # every session of a run has the same setting

    arrivals: list[float] = []
    with open_session(client_config(ZenohSettings(), endpoint)) as s:
        sub = s.declare_subscriber(KEY, direct(lambda x: arrivals.append(time.monotonic())))
        ready.set()
        time.sleep(RUN_S + 1.0)
        sub.undeclare()
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:], strict=False)]
    report.put((len(arrivals), max(gaps, default=RUN_S)))


def _publisher(endpoint: str, wait_close_us: int, go) -> None:
    import zenoh

    from tartarus_py.backends.zenoh import session
    from tartarus_py.backends.zenoh.session import client_config, open_session
    from tartarus_py.config import ZenohSettings

    session.WAIT_CLOSE_US = wait_close_us

    go.wait()
    frame = b"x" * 2000
    with open_session(client_config(ZenohSettings(), endpoint)) as s:
        pub = s.declare_publisher(KEY, congestion_control=zenoh.CongestionControl.BLOCK)
        end = time.monotonic() + RUN_S
        while time.monotonic() < end:
            try:
                pub.put(frame)
            except zenoh.ZError:
                pass
        pub.undeclare()


def measure(wait_close_us: int) -> tuple[int, float]:
    """(frames the healthy subscriber got, its longest gap in s) with this wait."""
    from tartarus_py.backends.zenoh import session
    from tartarus_py.config import ZenohSettings

    ctx = mp.get_context("spawn")
    session.WAIT_CLOSE_US = wait_close_us  # read when the configs below are built
    report, go = ctx.Queue(), ctx.Event()
    router = session.open_session(session.router_config(ZenohSettings(listen="tcp/127.0.0.1:0")))
    try:
        ep = session.router_locators(router)[0]
        readies = [ctx.Event(), ctx.Event()]
        w = wait_close_us
        subs = [ctx.Process(target=_subscriber, args=(ep, w, report, r)) for r in readies]
        pub = ctx.Process(target=_publisher, args=(ep, w, go))
        procs = [*subs, pub]
        for p in procs:
            p.start()
        for r in readies:
            r.wait(30)
        go.set()
        time.sleep(1.0)
        os.kill(subs[1].pid, signal.SIGSTOP)  # the hung node
        subs[0].join(RUN_S + 20)
        healthy = report.get(timeout=10)
        os.kill(subs[1].pid, signal.SIGKILL)
        for p in procs:
            p.join(10)
            if p.is_alive():
                p.kill()
                p.join(5)
        return healthy
    finally:
        router.close()


def main() -> None:
    from tartarus_py.backends.zenoh import session

    ours = session.WAIT_CLOSE_US
    base_n, base_gap = measure(5_000_000)  # zenoh's default
    n, gap = measure(ours)
    print(
        f"one SIGSTOPped subscriber of a BLOCK publisher: the healthy subscriber's longest gap "
        f"{base_gap:.2f} s with zenoh's default wait_before_close (5 s, {base_n} frames), "
        f"{gap:.2f} s with ours ({ours / 1e6:g} s, {n} frames) = {gap / base_gap:.2f} x"
    )


if __name__ == "__main__":
    main()
