"""Benchmark of the hardened wire (issue 11): microseconds per frame, 100 B and 2 KB, of the
frame as nodes now send and check it, next to the frame as it was before (measured in the
same process, so the ratio is what counts on a noisy machine).

Before: ``Envelope(src, epoch, msg)``, the MAC over the body alone, no replay check.
Now: ``Envelope(src, epoch, seq, dst, msg)``, the MAC over the channel and the body (the
channel is in the precomputed HMAC state), and on receipt the replay window and the addressee
check a zenoh node makes (backends/zenoh/links.py).
Run: .venv/bin/python bench/bench_codec.py
"""

from __future__ import annotations

import timeit
from typing import Annotated, Any, Generic, TypeVar, Union

import msgspec

from tartarus_py.core.codec import Codec
from tartarus_py.core.replay import ReplayWindow
from tartarus_py.experiments.orgate.experiment import OrGateSharing
from tartarus_py.experiments.orgate.nodes import Controller
from tartarus_py.ipm.ipkt import Payload

M = TypeVar("M")
KEY = b"k" * 32


class OldEnvelope(
    msgspec.Struct, Generic[M], frozen=True, forbid_unknown_fields=True, array_like=True
):
    """The envelope before issue 11, for the baseline."""

    src: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    epoch: Annotated[int, msgspec.Meta(ge=0, le=2**62)]
    msg: M


def _message(size: int) -> Controller:
    return Controller(payload=Payload(weights=[0.5] * max(1, (size - 60) // 9), fitness=3.0))


def _best(fn: Any, n: int) -> float:
    return min(timeit.repeat(fn, number=n, repeat=7)) / n * 1e6


def measure(size: int, n: int = 20_000) -> dict[str, float]:
    msg = _message(size)
    wire = OrGateSharing.wire
    old = Codec(KEY, OldEnvelope[Union[wire.messages]])  # noqa: UP007
    old_cls = OldEnvelope
    new = wire.codec(KEY)
    old_frame = old.seal(old_cls(1, 0, msg))
    new_frame = new.encode(1, msg, 0, 1, -1)
    window = ReplayWindow()
    seq = [0]

    def new_send() -> bytes:
        seq[0] += 1
        return new.encode(1, msg, 0, seq[0], -1)

    def new_receive() -> bool:
        # A fresh number each time, as a live stream has; the check a node makes on it.
        seq[0] += 1
        env = new.decode(new_frame)
        return (env.dst == -1 or env.dst == 0) and window.fresh(env.src, seq[0])

    return {
        "bytes_old": len(old_frame),
        "bytes_new": len(new_frame),
        "send_old": _best(lambda: old.seal(old_cls(1, 0, msg)), n),
        "send_new": _best(new_send, n),
        "recv_old": _best(lambda: old.decode(old_frame), n),
        "recv_new": _best(new_receive, n),
    }


def main() -> None:
    for size in (100, 2000):
        m = measure(size)
        old, new = m["send_old"] + m["recv_old"], m["send_new"] + m["recv_new"]
        print(
            f"frame ~{size:>4} B ({m['bytes_old']} -> {m['bytes_new']} bytes): "
            f"encode+MAC {m['send_old']:.2f} -> {m['send_new']:.2f} us, "
            f"check+decode {m['recv_old']:.2f} -> {m['recv_new']:.2f} us "
            f"(+ replay window and addressee); per frame {old:.2f} -> {new:.2f} us "
            f"= {new / old:.2f} x before"
        )


if __name__ == "__main__":
    main()
