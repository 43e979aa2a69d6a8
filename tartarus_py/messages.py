"""The messages nodes exchange, as msgspec schemas (a tagged union), and their accounting kinds."""

from __future__ import annotations

from typing import Annotated

import msgspec

from tartarus_py.ipm.ipkt import IPkt, Payload

__all__ = [
    "KIND",
    "KINDS",
    "Antibodies",
    "Controller",
    "Envelope",
    "Hello",
    "HelloReply",
    "Message",
    "Migrate",
]

_Seq = Annotated[int, msgspec.Meta(ge=0, le=2**62)]


class Controller(msgspec.Struct, frozen=True, tag="ctl", forbid_unknown_fields=True):
    """Broadcast sharing (social learning): a node's champion and its fitness."""

    payload: Payload


class Hello(msgspec.Struct, frozen=True, tag="hello", forbid_unknown_fields=True):
    """An iPkt host asks who its neighbours are (DESIGN.md §7: only hosts send hellos)."""

    seq: _Seq


class HelloReply(msgspec.Struct, frozen=True, tag="reply", forbid_unknown_fields=True):
    """A neighbour answers a hello, echoing its sequence number."""

    seq: _Seq


class Migrate(msgspec.Struct, frozen=True, tag="ipkt", forbid_unknown_fields=True):
    """An iPkt moving to its next host."""

    ipkt: IPkt


class Antibodies(msgspec.Struct, frozen=True, tag="abs", forbid_unknown_fields=True):
    """Immune learner, broadcast sharing: antibodies as (paratope, weights, C) payloads."""

    items: Annotated[list[Payload], msgspec.Meta(min_length=1, max_length=256)]


Message = Controller | Hello | HelloReply | Migrate | Antibodies


class Envelope(msgspec.Struct, frozen=True, forbid_unknown_fields=True, array_like=True):
    """What is signed and sent: the sender's id, the topology epoch it sent in, the message.

    The epoch lets a receiver in another process check that the link existed when the frame
    was sent (DESIGN.md §4), whatever the delay.
    """

    src: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    epoch: Annotated[int, msgspec.Meta(ge=0, le=2**62)]
    msg: Message


# Counter names per message kind (DESIGN.md §4).
KIND = {
    Controller: "controller",
    Hello: "hello",
    HelloReply: "hello-reply",
    Migrate: "ipkt-migration",
    Antibodies: "antibodies",
}
KINDS = tuple(KIND.values())
