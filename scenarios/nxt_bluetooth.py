"""A brick over Bluetooth without PyBluez or rfcomm: Python's own RFCOMM socket, framed as
nxt-python's Bluetooth backend frames it, handed to nxt-python's unmodified `Brick`
(docs/nxt.md, "Bluetooth").

nxt-python's Bluetooth backend needs PyBluez, which no longer installs from pip, and `rfcomm
bind` needs root, is deprecated and does not survive a reboot. Linux's Python has RFCOMM
sockets built in (`socket.AF_BLUETOOTH`, when it was built with the BlueZ headers, as
Raspberry Pi OS's python3 is): a paired brick is reached on channel 1 of its address.
"""

from __future__ import annotations

import socket
import struct
from typing import Any

__all__ = ["RfcommSock", "connect_bluetooth"]

CHANNEL = 1  # the NXT's serial port profile


class RfcommSock:
    """nxt-python's brick socket interface (`send`, `recv`, `close`) over a connected stream
    socket: each telegram after its 2-byte little-endian length, as the NXT's Bluetooth
    link frames it (USB does not)."""

    def __init__(self, sock: socket.socket, host: str = "") -> None:
        self._sock = sock  # `_sock`: where the body sets its read timeout (nxt_body.py)
        self.host = host

    def __str__(self) -> str:
        return f"Bluetooth {self.host}"

    def send(self, data: bytes) -> None:
        self._sock.sendall(struct.pack("<H", len(data)) + data)

    def recv(self) -> bytes:
        (size,) = struct.unpack("<H", self._exactly(2))
        return self._exactly(size)

    def _exactly(self, n: int) -> bytes:
        """n bytes: a stream socket may return a telegram in pieces."""
        out = b""
        while len(out) < n:
            chunk = self._sock.recv(n - len(out))
            if not chunk:
                raise ConnectionError("the brick closed the Bluetooth link")
            out += chunk
        return out

    def close(self) -> None:
        self._sock.close()


def connect_bluetooth(host: str, timeout: float) -> Any:
    """An nxt-python Brick at Bluetooth address `host` (paired already), or OSError saying
    why; a Python without Bluetooth sockets is a RuntimeError."""
    import nxt.brick

    family = getattr(socket, "AF_BLUETOOTH", None)
    if family is None:
        raise RuntimeError(
            "this Python has no Bluetooth sockets (built without the BlueZ headers): use the "
            "system's python3 for the venv (python3 -m venv), or an rfcomm device file"
        )
    sock = socket.socket(family, socket.SOCK_STREAM, socket.BTPROTO_RFCOMM)  # type: ignore[attr-defined]
    sock.settimeout(timeout)
    try:
        sock.connect((host, CHANNEL))
    except OSError:
        sock.close()
        raise
    return nxt.brick.Brick(RfcommSock(sock, host))
