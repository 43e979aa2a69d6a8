"""The wire codec: schema'd MessagePack inside an HMAC-SHA256 frame (docs/architecture.md,
"The wire").

A frame is ``mac (32 bytes) || msgpack(envelope)``, the MAC taken with the swarm key over the
rest. Decoding checks the MAC before parsing and parses only into the given schema (an
experiment's `Wire` envelope, or the zenoh control envelope), so a forged, truncated or
corrupt frame is a counted rejection (`Rejected`), never code execution. Both backends put
exactly these bytes on their links, and byte counters count them.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import typing
from typing import Any

import msgspec

__all__ = ["MAC_SIZE", "MAX_FRAME", "Codec", "Rejected"]

MAC_SIZE = 32
MAX_FRAME = 1 << 20
"""The largest frame a codec looks at (1 MiB; zenoh itself would carry 1 GiB): a bigger one is
refused as `size` before its MAC is computed or a byte of it parsed. Node data frames have a
smaller cap (core/wire.py)."""


class Rejected(Exception):
    """A frame from the network was refused; `reason` is one of short, size, mac, schema."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


class Codec:
    """Encodes and authenticates messages with one swarm key; decodes into `schema` only
    (a `Wire`'s envelope for node messages, `ControlEnvelope` for a zenoh run's control)."""

    def __init__(self, key: bytes | None, schema: Any, max_frame: int = MAX_FRAME) -> None:
        self.schema = schema
        self.max_frame = max_frame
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
        self._outer = hashlib.sha256(bytes(b ^ 0x5C for b in block))

    def mac(self, body: bytes | memoryview) -> bytes:
        """HMAC-SHA256 of `body` with the swarm key."""
        inner = self._inner.copy()
        inner.update(body)
        outer = self._outer.copy()
        outer.update(inner.digest())
        return outer.digest()

    def seal(self, envelope: Any) -> bytes:
        body = self._enc.encode(envelope)
        return self.mac(body) + body

    def encode(self, src: int, msg: Any, epoch: int = 0) -> bytes:
        """A node message from `src`, sent in topology epoch `epoch`."""
        return self.seal(self._envelope(src, epoch, msg))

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
        except (msgspec.DecodeError, msgspec.ValidationError) as exc:
            # Only reachable with a valid MAC, i.e. a buggy or compromised swarm member.
            raise Rejected("schema", str(exc)) from None
