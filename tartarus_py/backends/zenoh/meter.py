"""Where a zenoh node's CPU goes once its run has started (docs/zenoh.md, "What a node costs").

Always: the process's CPU from `go` to its report (`run`), and of it the part zenoh's own
threads took (`zenoh-threads`: the process's CPU less its main thread's). With
`--cpu-parts` the main thread's share is split further, by its thread CPU clock around each
call: `logic` (the node's handlers), `codec` (encode + MAC, check + decode), `zenoh` (puts,
taking frames, waiting) and `loop` (the rest: the driver's own bookkeeping). Each reading
costs a system call (about a microsecond), so the split is off by default and a bench
compares a run with it against one without.
"""

from __future__ import annotations

import time
from collections import Counter
from typing import Any

__all__ = ["Meter", "TimedCodec"]

_clock = time.thread_time


class Meter:
    """CPU seconds of one node process by part, from `start()` (its go) to `parts()`; with
    `share` nodes in the process (packed), each is booked an equal share of the process's and
    its main thread's CPU (the parts timed around its own calls are its own)."""

    def __init__(self, split: bool, share: int = 1) -> None:
        self.split = split
        self.share = max(1, share)
        self.acc: Counter[str] = Counter()  # main-thread seconds: interp, codec, put, take
        self._go: tuple[float, float] | None = None

    def start(self) -> None:
        self._go = (time.process_time(), _clock())

    def parts(self) -> dict[str, float]:
        """{'run', 'zenoh-threads'} and, when split, {'logic', 'codec', 'zenoh', 'loop'}."""
        if self._go is None:
            return {}
        proc = (time.process_time() - self._go[0]) / self.share
        main = (_clock() - self._go[1]) / self.share
        out = {"run": proc, "zenoh-threads": max(0.0, proc - main)}
        if self.split:
            a = self.acc
            out["codec"] = a["codec"]
            out["zenoh"] = a["put"] + a["take"]
            out["logic"] = max(0.0, a["interp"] - a["codec"] - a["put"])
            out["loop"] = max(0.0, main - a["interp"] - a["take"])
        return {k: round(v, 6) for k, v in out.items()}

    def timed(self, part: str, fn: Any) -> Any:
        """`fn`, adding its thread CPU to `part` when splitting (else `fn` itself)."""
        if not self.split:
            return fn
        acc = self.acc

        def run(*args: Any, **kw: Any) -> Any:
            t = _clock()
            try:
                return fn(*args, **kw)
            finally:
                acc[part] += _clock() - t

        return run


class TimedCodec:
    """A codec whose encode and decode count as `codec` in a splitting meter."""

    def __init__(self, codec: Any, meter: Meter) -> None:
        self._codec = codec
        self.encode = meter.timed("codec", codec.encode)
        self.decode = meter.timed("codec", codec.decode)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._codec, name)
