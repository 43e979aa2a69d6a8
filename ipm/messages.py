"""The iPkt protocol's messages (docs/architecture.md, "iPkts"): hello, hello-reply, migrate.

Every experiment whose nodes host iPkts puts these on its wire. Only hosts send hellos; any
node answers one.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

import msgspec

from tartarus_py.ipm.ipkt import IPkt

__all__ = ["MESSAGES", "Hello", "HelloReply", "Migrate"]

_Seq = Annotated[int, msgspec.Meta(ge=0, le=2**62)]


class Hello(msgspec.Struct, frozen=True, tag="hello", forbid_unknown_fields=True):
    """An iPkt host asks who its neighbours are."""

    kind: ClassVar[str] = "hello"
    # Its receiver replies at once, within the sender's hello_timeout: a network backend
    # hands it over on arrival, not at the receiver's next iteration (core/wire.py).
    answered: ClassVar[bool] = True
    seq: _Seq


class HelloReply(msgspec.Struct, frozen=True, tag="reply", forbid_unknown_fields=True):
    """A neighbour answers a hello, echoing its sequence number."""

    kind: ClassVar[str] = "hello-reply"
    seq: _Seq


class Migrate(msgspec.Struct, frozen=True, tag="ipkt", forbid_unknown_fields=True):
    """An iPkt moving to its next host."""

    kind: ClassVar[str] = "ipkt-migration"
    ipkt: IPkt


MESSAGES = (Hello, HelloReply, Migrate)
