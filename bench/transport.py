"""Transport throughput for bench_zenoh.py: one publisher (this process) and one receiver (a
spawned process) through a router, frames of one size on one key.

Three receivers, each in its own process so that no GIL is shared with the publisher:
`raw-callback` (zenoh-python's direct callback, the GIL per sample), `raw-channel` (a
`FifoChannel` drained in the receiver's loop: `recv`, then `try_recv` until empty) and
`ours`: a node's real path, the project's `Inbox` taken by its loop (`frame()`, waiting on
its event when empty, as a node does until its next deadline) and every frame checked and
decoded by the run's codec, from frames the sender encoded and MACed each time and put as
`Links.put` does (a parsed key expression, BLOCK).
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.inbox import Inbox
from tartarus_py.backends.zenoh.keys import Keys
from tartarus_py.backends.zenoh.session import client_config, direct, open_session
from tartarus_py.config import ZenohSettings
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.ipm.ipkt import Payload

KEY = b"k" * 32
RUN = "bench"


def message(size: int) -> Controller:
    """A controller message whose frame is about `size` bytes."""
    return Controller(payload=Payload(weights=[0.5] * max(1, (size - 60) // 9), fitness=3.0))


def _receiver(endpoint: str, mode: str, count: int, conn: Any) -> None:
    keys = Keys(RUN)
    codec = OrGateSharing.wire.codec(KEY)
    with open_session(client_config(ZenohSettings(), endpoint), joining=endpoint) as s:
        got = 0
        done = threading.Event()
        if mode == "raw-callback":

            def cb(sample: Any) -> None:
                nonlocal got
                sample.payload.to_bytes()
                got += 1
                if got == count:
                    done.set()

            sub = s.declare_subscriber(keys.inbox(1), direct(cb))
            conn.send("ready")
            done.wait(120)
            t_end = time.perf_counter()
            sub.undeclare()
        elif mode == "raw-channel":
            sub = s.declare_subscriber(keys.inbox(1), zenoh.handlers.FifoChannel(20_000))
            conn.send("ready")
            while got < count:
                sub.recv().payload.to_bytes()
                got += 1
                while got < count and (x := sub.try_recv()) is not None:
                    x.payload.to_bytes()
                    got += 1
            t_end = time.perf_counter()
            sub.undeclare()
        else:
            inbox = Inbox(s, keys, 1, ("ctl", "topo"))
            conn.send("ready")
            decode = codec.decode
            while got < count:
                f = inbox.frame()
                if f is None:
                    inbox.wait(0.001)
                    continue
                decode(f[0])
                got += 1
            t_end = time.perf_counter()
            inbox.close()
        conn.send(t_end)


def throughput(endpoint: str, size: int, count: int) -> dict[str, float]:
    """Messages per second for each receiver, the same frames' size and count."""
    ctx = mp.get_context("spawn")
    codec = OrGateSharing.wire.codec(KEY)
    msg = message(size)
    raw = b"x" * len(codec.encode(0, msg, 0, 1))
    keys = Keys(RUN)
    out = {}
    with open_session(client_config(ZenohSettings(), endpoint), joining=endpoint) as s:
        key = zenoh.KeyExpr(keys.rx(1, 0))
        block = zenoh.CongestionControl.BLOCK
        for mode in ("raw-callback", "raw-channel", "ours"):
            here, there = ctx.Pipe()
            proc = ctx.Process(target=_receiver, args=(endpoint, mode, count, there))
            proc.start()
            try:
                if not here.poll(30):
                    raise RuntimeError(f"the {mode} receiver did not start")
                here.recv()
                time.sleep(0.3)  # its subscription reaches the router
                t0 = time.perf_counter()
                if mode == "ours":
                    encode = codec.encode
                    for seq in range(1, count + 1):
                        s.put(key, encode(0, msg, 0, seq, 1), congestion_control=block)
                else:
                    for _ in range(count):
                        s.put(key, raw, congestion_control=block)
                if not here.poll(120):
                    raise RuntimeError(f"the {mode} receiver did not finish")
                out[mode] = count / (here.recv() - t0)
            finally:
                proc.join(10)
                if proc.is_alive():
                    proc.kill()
                    proc.join(5)
    return out


def codec_cost(size: int, n: int = 20000) -> tuple[float, float]:
    """Microseconds to encode and to decode one frame of about `size` bytes (best of 5)."""
    import timeit

    codec = OrGateSharing.wire.codec(KEY)
    msg = message(size)
    frame = codec.encode(1, msg, 0, 1)
    enc = min(timeit.repeat(lambda: codec.encode(1, msg, 0, 7), number=n, repeat=5))
    dec = min(timeit.repeat(lambda: codec.decode(frame), number=n, repeat=5))
    return enc / n * 1e6, dec / n * 1e6
