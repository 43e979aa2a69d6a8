"""Communication counters and radio energy (docs/architecture.md, "Accounting").

Every transmission counts sends at its sender and one receive at each node that gets it, per
message kind, in messages and in bytes of the encoded frame. In `unicast` counting a broadcast
to k neighbours is k sends (as over Tartarus' TCP links); in `radio` counting it is one send.
A radio broadcast with no neighbour still costs its one send: the radio transmits regardless.
Energy follows the first-order radio model: E_tx = (E_elec + ε_amp·d²)·bits per transmission,
E_rx = E_elec·bits per reception.
"""

from __future__ import annotations

__all__ = ["Accounting"]


class Accounting:
    """Per node and per message kind (the experiment's `Wire.kinds`): messages and bytes."""

    def __init__(self, n: int, counting: str, kinds: tuple[str, ...]) -> None:
        if counting not in ("unicast", "radio"):
            raise ValueError(f"unknown counting {counting!r}")
        self.n = n
        self.kinds = kinds
        self.radio = counting == "radio"
        self.sends = {k: [0] * n for k in kinds}
        self.receives = {k: [0] * n for k in kinds}
        self.bytes_sent = {k: [0] * n for k in kinds}
        self.bytes_received = {k: [0] * n for k in kinds}

    def transmit(self, src: int, kind: str, nbytes: int, fanout: int, broadcast: bool) -> None:
        """Count the sends of one transmission to `fanout` receivers."""
        copies = 1 if (broadcast and self.radio) else fanout
        self.sends[kind][src] += copies
        self.bytes_sent[kind][src] += copies * nbytes

    def receive(self, dst: int, kind: str, nbytes: int) -> None:
        self.receives[kind][dst] += 1
        self.bytes_received[kind][dst] += nbytes

    def node_counts(self, node: int) -> dict[str, list[int]]:
        """Node `node`'s counters per kind: [sends, receives, bytes_sent, bytes_received]."""
        return {
            k: [
                self.sends[k][node],
                self.receives[k][node],
                self.bytes_sent[k][node],
                self.bytes_received[k][node],
            ]
            for k in self.kinds
        }

    def totals(self) -> dict[str, int]:
        return {
            "sends": sum(map(sum, self.sends.values())),
            "receives": sum(map(sum, self.receives.values())),
            "bytes_sent": sum(map(sum, self.bytes_sent.values())),
            "bytes_received": sum(map(sum, self.bytes_received.values())),
        }

    def by_kind(self) -> dict[str, dict[str, int]]:
        return {
            k: {
                "sends": sum(self.sends[k]),
                "receives": sum(self.receives[k]),
                "bytes_sent": sum(self.bytes_sent[k]),
                "bytes_received": sum(self.bytes_received[k]),
            }
            for k in self.kinds
        }

    @staticmethod
    def energy_j(
        bytes_sent: int, bytes_received: int, *, e_elec: float, e_amp: float, distance_m: float
    ) -> float:
        """First-order radio model over all transmissions and receptions."""
        return 8 * bytes_sent * (e_elec + e_amp * distance_m**2) + 8 * bytes_received * e_elec
