"""How the body reaches a brick besides nxt-python's own backends: over Bluetooth without
PyBluez or rfcomm (Python's own RFCOMM socket, framed as nxt-python's Bluetooth backend frames
it, handed to nxt-python's unmodified `Brick`; docs/nxt.md, "Bluetooth"), and with reads that
give up when the brick falls silent (`read_timeout`).

nxt-python's Bluetooth backend needs PyBluez, which no longer installs from pip, and `rfcomm
bind` needs root, is deprecated and does not survive a reboot. Linux's Python has RFCOMM
sockets built in (`socket.AF_BLUETOOTH`, when it was built with the BlueZ headers, as
Raspberry Pi OS's python3 is): a paired brick is reached on channel 1 of its address.
"""

from __future__ import annotations

import socket
import struct
import termios
from typing import Any

__all__ = ["RfcommSock", "connect_bluetooth", "read_timeout"]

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


def read_timeout(brick: Any, seconds: float) -> None:
    """Make a brick's reads give up after `seconds` of silence. nxt-python opens a devfile
    (an rfcomm port, the emulator's pty) with VMIN=1, VTIME=0 and a Bluetooth socket blocking,
    so a brick that stops answering would block a read (and the watchdog's stop) forever.
    (Its USB backend reads with pyusb's own timeout.)"""
    sock = getattr(brick, "_sock", None)
    bt = getattr(sock, "_sock", None)
    if bt is not None and hasattr(bt, "settimeout"):
        bt.settimeout(seconds)
        return
    device = getattr(sock, "_device", None)
    if device is None or not hasattr(device, "fileno"):
        return
    try:
        attrs = termios.tcgetattr(device.fileno())
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = max(1, min(255, round(seconds * 10)))
        termios.tcsetattr(device.fileno(), termios.TCSANOW, attrs)
    except (termios.error, OSError, struct.error):
        pass
