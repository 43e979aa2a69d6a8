"""The wire codec: schema'd MessagePack inside an HMAC-SHA256 frame (docs/architecture.md,
"The wire").

A frame is ``mac (32 bytes) || msgpack(envelope)``, the MAC taken with the key over the
codec's *channel* and the rest: a frame signed for one channel (node data, control, topology,
status...) is refused on any other, and a zenoh run signs with a key of its own
(`run_key`), so no frame of one run is valid in another (docs/architecture.md, "Frames
that cannot be replayed"). Decoding checks the MAC before parsing and parses only into the
given schema (an experiment's `Wire` envelope, or the zenoh control envelope), so a forged,
truncated or corrupt frame is a counted rejection (`Rejected`), never code execution. Both
backends put exactly these bytes on their links, and byte counters count them.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import typing
from typing import Any

import msgspec

from tartarus_py.core.errors import TartarusError

__all__ = ["MAC_SIZE", "MAX_FRAME", "Codec", "Rejected", "run_key"]

MAC_SIZE = 32
MAX_FRAME = 1 << 20
"""The largest frame a codec looks at (1 MiB; zenoh itself would carry 1 GiB): a bigger one is
refused as `size` before its MAC is computed or a byte of it parsed. Node data frames have a
smaller cap (core/wire.py)."""


def run_key(swarm_key: bytes, run: str, nonce: bytes) -> bytes:
    """The key one zenoh run signs with: HMAC-SHA256 of the run id and the controller's
    random nonce under the swarm key. A frame recorded in one run (a signed `Stop`, a status)
    is worthless in every other, even with a swarm key kept for years."""
    label = b"tartarus run key\0" + run.encode() + b"\0" + nonce
    return hmac.digest(swarm_key, label, "sha256")


class Rejected(TartarusError):
    """A frame from the network was refused; `reason` is one of short, size, mac, schema
    (anything the parser raised on a frame whose MAC held)."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


class Codec:
    """Encodes and authenticates messages with one key on one channel; decodes into `schema`
    only (a `Wire`'s envelope for node messages, `ControlEnvelope` for a zenoh run's control).
    The MAC is HMAC-SHA256 over ``len(channel) || channel || body``: with the channel in the
    precomputed inner state, binding it costs nothing per frame."""

    def __init__(
        self, key: bytes | None, schema: Any, max_frame: int = MAX_FRAME, channel: bytes = b""
    ) -> None:
        if len(channel) > 255:
            raise ValueError("a channel name is at most 255 bytes")
        self.schema = schema
        self.max_frame = max_frame
        self.channel = channel
        # Envelope[Union[...]] decodes; its plain class builds (a generic alias's call is slow).
        self._envelope = typing.get_origin(schema) or schema
        self.key = key if key is not None else secrets.token_bytes(32)
        if len(self.key) < 16:
            raise ValueError("the swarm key must be at least 16 bytes")
        self._enc = msgspec.msgpack.Encoder()
        self._dec = msgspec.msgpack.Decoder(schema)
        # HMAC-SHA256 (RFC 2104) with the keyed inner and outer hash states computed once:
        # `hmac.digest` redoes the key schedule and OpenSSL 3's digest lookup on every call,
        # twice the cost for a small frame. Same bytes (tests/test_codec.py checks).
        block = (hashlib.sha256(self.key).digest() if len(self.key) > 64 else self.key).ljust(
            64, b"\0"
        )
        self._inner = hashlib.sha256(bytes(b ^ 0x36 for b in block))
        if channel:
            self._inner.update(bytes([len(channel)]) + channel)
        self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in block))

    def mac(self, body: bytes | memoryview) -> bytes:
        """HMAC-SHA256 of the channel and `body` with the codec's key."""
        inner = self._inner.copy()
        inner.update(body)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.digest()

    def seal(self, envelope: Any) -> bytes:
        body = self._enc.encode(envelope)
        return self.mac(body) + body

    def encode(self, src: int, msg: Any, epoch: int = 0, seq: int = 1, dst: int = -1) -> bytes:
        """A node message from `src`, sent in topology epoch `epoch` as its `seq`-th frame,
        to `dst` (-1: a broadcast, to every neighbour of the epoch)."""
        return self.seal(self._envelope(src, epoch, seq, dst, msg))

    def decode(self, frame: bytes) -> Any:
        if len(frame) <= MAC_SIZE:
            raise Rejected("short", f"{len(frame)} bytes")
        if len(frame) > self.max_frame:
            raise Rejected("size", f"{len(frame)} bytes, at most {self.max_frame}")
        view = memoryview(frame)  # no copies of the body on the way to the parser
        body = view[MAC_SIZE:]
        if not hmac.compare_digest(view[:MAC_SIZE], self.mac(body)):
            raise Rejected("mac")
        try:
            return self._dec.decode(body)
        except Exception as exc:  # noqa: BLE001 - whatever a frame makes the parser do
            # Only reachable with a valid MAC, i.e. a buggy or compromised swarm member. Not
            # only msgspec's own errors: a value nested thousands deep is a RecursionError,
            # and no frame may end a run (docs/zenoh.md, "Frames and identities").
            raise Rejected("schema", f"{type(exc).__name__}: {exc}"[:200]) from None
