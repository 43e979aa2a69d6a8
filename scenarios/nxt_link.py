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

from tartarus_py.core.errors import TartarusError, one_line

__all__ = [
    "GIVE_UP_S",
    "READ_TIMEOUT_S",
    "RESET_COUNT",
    "RETRY_S",
    "LinkError",
    "RfcommSock",
    "ask_distance",
    "connect_bluetooth",
    "open_brick",
    "raw_command",
    "read_distance",
    "read_timeout",
]

CHANNEL = 1  # the NXT's serial port profile
RESET_COUNT = 0x21  # RC_UPDATE_RESET_COUNT (src/c_cmd.c): nxt-python has no call for it
RETRY_S = (0.5, 1.0, 2.0)  # a silent brick's link is reopened after each of these waits
READ_TIMEOUT_S = 2.0  # silence before a read gives up (the brick is silent)
GIVE_UP_S = READ_TIMEOUT_S * (1 + 2 * len(RETRY_S)) + sum(RETRY_S)
"""The longest a step can take before a silent brick is given up: the read, then each
reopening's wait and its two keep-alives (17.5 s). A robot's node is not judged gone sooner
(backends/zenoh/liveness.py GONE_GRACE_S)."""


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
        termios.tcflush(device.fileno(), termios.TCIFLUSH)  # what a link left unread
    except (termios.error, OSError, struct.error):
        pass


class LinkError(TartarusError, RuntimeError):
    """No brick could be opened there (one-line message)."""


def open_brick(device: str | None, timeout: float) -> Any:
    """An nxt-python Brick on a device file (rfcomm, the emulator's pty), 'usb', bt:ADDRESS,
    or the first found over USB or Bluetooth (None), its reads bounded by `timeout`."""
    import os

    try:
        import nxt.locator
    except ImportError:
        raise LinkError(
            "the NXT body needs nxt-python: pip install -e '.[nxt]' (or 'tartarus-py[nxt]')"
        ) from None
    where = {"usb": "USB", None: "USB or Bluetooth", "": "USB or Bluetooth"}.get(device)
    if device and device.startswith("bt:"):
        where = f"Bluetooth {device[3:]}"
    elif where is None and device and not os.path.exists(device):
        raise LinkError(f"no NXT brick at {device}: no such device file")
    try:
        if device == "usb":
            brick = nxt.locator.find(backends=["usb"], config=None)
        elif device and device.startswith("bt:"):  # Python's own RFCOMM socket
            brick = connect_bluetooth(device[3:], timeout)
        elif device:
            brick = nxt.locator.find(backends=["devfile"], filename=device, config=None)
        else:
            brick = nxt.locator.find(backends=["usb", "bluetooth"], config=None)
    except termios.error:  # nxt-python puts the device in raw mode first
        raise LinkError(
            f"no NXT brick at {device}: it is not a serial device (give a Bluetooth rfcomm "
            "port or the path `tartarus nxt-emulator` prints)"
        ) from None
    except Exception as exc:  # noqa: BLE001 - nxt-python raises many kinds
        raise LinkError(f"no NXT brick at {where or device}: {one_line(exc)}") from None
    read_timeout(brick, timeout)
    return brick


def raw_command(brick: Any, opcode: int, *args: int, reply: bool = False) -> bool:
    """A direct command nxt-python has no call for, through its own transport and lock;
    with `reply`, whether the brick said OK."""
    with brick._lock:
        brick._sock.send(bytes((0x00 if reply else 0x80, opcode, *args)))
        if not reply:
            return True
        answer = brick._sock.recv()
    return len(answer) >= 3 and answer[1] == opcode and answer[2] == 0


def ask_distance(brick: Any, port: Any) -> None:
    """Start the ultrasonic's I2C read of its distance register (LS_WRITE: 2 bytes out,
    address and register 0x42, 1 back), no reply."""
    raw_command(brick, 0x0F, port.value, 2, 1, 0x02, 0x42)


def read_distance(brick: Any, port: Any) -> bytes:
    """The bytes of the read `ask_distance` started: by the next control step its I2C
    transaction (a few ms) is long done, so this is one round trip instead of three or more;
    if not yet, polled as nxt-python polls."""
    import nxt.error

    try:
        return brick.ls_read(port)
    except nxt.error.I2CPendingError:
        for _ in range(30):
            try:
                if brick.ls_get_status(port) >= 1:
                    return brick.ls_read(port)
            except nxt.error.I2CPendingError:
                pass
    raise RuntimeError("the ultrasonic sensor never answered (ls_get_status)")
