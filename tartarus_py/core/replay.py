"""Replay windows: which frame numbers each sender has used (docs/architecture.md, "Frames that
cannot be replayed").

Every signed frame carries its sender's sequence number (1, 2, 3...). A receiver keeps, per
sender, the highest number seen and a bitmap of the WINDOW numbers below it, as IPsec does
(RFC 4303, section 3.4.3): a frame is fresh once; one already seen, or older than the window,
is a replay. The window tolerates reordering between a sender's frames (a broadcast and a
unicast on different keys) up to WINDOW frames.
"""

from __future__ import annotations

__all__ = ["WINDOW", "ReplayWindow"]

WINDOW = 1024
_FULL = (1 << WINDOW) - 1


class ReplayWindow:
    """Per sender: the highest sequence number seen and which of the WINDOW below it were."""

    def __init__(self) -> None:
        self._top: dict[int, int] = {}
        self._seen: dict[int, int] = {}  # bit k: number top-k has been seen

    def fresh(self, sender: int, seq: int) -> bool:
        """True the first time (sender, seq) is shown, False ever after (and for seq < 1)."""
        top = self._top.get(sender, 0)
        if seq > top:
            shift = seq - top
            seen = self._seen.get(sender, 0)
            self._seen[sender] = ((seen << shift) | 1) & _FULL if shift < WINDOW else 1
            self._top[sender] = seq
            return True
        offset = top - seq
        if seq < 1 or offset >= WINDOW:
            return False
        seen = self._seen[sender]
        bit = 1 << offset
        if seen & bit:
            return False
        self._seen[sender] = seen | bit
        return True
