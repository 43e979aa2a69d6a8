"""What travels between nodes: an experiment's messages in one signed envelope.

Each experiment names the messages its nodes exchange (msgspec structs with a tag and a
`kind`, the accounting counter they are counted under). A `Wire` makes of them the tagged
union a frame may decode to, so a node decodes only into its own experiment's schemas, and
the accounting counts exactly those kinds (docs/architecture.md, "The wire").
"""

from __future__ import annotations

from typing import Annotated, Any, Generic, TypeVar, Union

import msgspec

from tartarus_py.core.codec import Codec

__all__ = ["Envelope", "Wire"]

M = TypeVar("M")


class Envelope(
    msgspec.Struct, Generic[M], frozen=True, forbid_unknown_fields=True, array_like=True
):
    """What is signed and sent: the sender's id, the topology epoch it sent in, the sender's
    frame number, the addressee (-1: every neighbour), the message.

    The epoch lets a receiver in another process check that the link existed when the frame
    was sent, whatever the delay (docs/interpretations.md, "Edges at send time"); `seq` lets
    it refuse a frame it has had before (a replay), `dst` one meant for another node.
    """

    src: Annotated[int, msgspec.Meta(ge=0, le=2**31)]
    epoch: Annotated[int, msgspec.Meta(ge=0, le=2**62)]
    seq: Annotated[int, msgspec.Meta(ge=1, le=2**62)]
    dst: Annotated[int, msgspec.Meta(ge=-1, le=2**31)]
    msg: M


DATA_FRAME = 256 * 1024
"""The largest node data frame (256 KiB): a broadcast of 256 antibodies is about 100 kB, an
iPkt with its program and a long `visited` list a few kB; a bigger frame is refused as `size`."""


class Wire:
    """The messages of one experiment: their union and their accounting kinds, in order."""

    def __init__(self, *messages: type) -> None:
        if not messages:
            raise ValueError("a wire needs at least one message type")
        for m in messages:
            if not isinstance(getattr(m, "kind", None), str):
                raise TypeError(f"{m.__name__} needs a class attribute `kind` (its counter)")
        self.messages = messages
        self.kinds: tuple[str, ...] = tuple(m.kind for m in messages)
        if len(set(self.kinds)) != len(self.kinds):
            raise ValueError(f"two messages share an accounting kind: {self.kinds}")
        self.kind_of: dict[type, str] = {m: m.kind for m in messages}
        # Types whose receiver answers at once (class attribute `answered = True`): a
        # network backend wakes the receiver for them; any other frame may wait for the
        # receiver's next iteration or timer, which changes nothing (it is answered by none).
        self.prompt: frozenset[type] = frozenset(
            m for m in messages if getattr(m, "answered", False)
        )
        self.envelope: Any = Envelope[Union[messages]]  # noqa: UP007 - a runtime union of types

    def codec(self, key: bytes | None = None) -> Codec:
        """A codec that signs with `key` on the `data` channel and decodes into this wire's
        messages only, none bigger than DATA_FRAME."""
        return Codec(key, self.envelope, max_frame=DATA_FRAME, channel=b"data")
