"""Where a set of runs goes: `--executor pool | dask | dask=ADDRESS` (docs/scaling.md, "Sweeps
on a cluster").

`pool`: watched worker processes on this machine (experiments/workers.py, the default).
`dask`: a Dask LocalCluster started here for the sweep, one worker process per --jobs.
`dask=ADDRESS`: the workers of a running Dask scheduler (`dask scheduler`, `dask worker` on
each machine). Dask's wire unpickles what reaches it, so whoever can talk to a scheduler runs
code on its workers and on its clients: an address is `tls://HOST:PORT` (certificates from
Dask's own TLS settings), or `tcp://` on this machine's loopback only.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass

from tartarus_py.config.fields import ConfigError

__all__ = ["Executor", "check_executor", "parse_executor"]

_ADDRESS = re.compile(r"(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):([0-9]{1,5})")


@dataclass(frozen=True)
class Executor:
    """`kind` 'pool' or 'dask'; `address` the scheduler's ('' : a LocalCluster here)."""

    kind: str = "pool"
    address: str = ""


def _loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def parse_executor(text: str, flag: str = "--executor") -> Executor:
    """The executor `text` names, or a one-line ConfigError naming `flag`."""
    if text == "pool":
        return Executor("pool")
    if text == "dask":
        return Executor("dask")
    kind, sep, address = str(text).partition("=")
    if kind != "dask" or not sep:
        raise ConfigError(f"{flag} {text!r} is not pool, dask or dask=tls://HOST:PORT")
    m = _ADDRESS.fullmatch(address)
    if m is None or not 1 <= int(m.group(3)) <= 65535:
        raise ConfigError(
            f"{flag} {text!r}: {address!r} is not a scheduler address like tls://HOST:PORT"
        )
    if m.group(1) == "tcp" and not _loopback(m.group(2)):
        raise ConfigError(
            f"{flag} {text!r}: a Dask scheduler unpickles what reaches it, so one on another "
            'machine needs tls:// with certificates (docs/scaling.md, "Sweeps on a cluster")'
        )
    return Executor("dask", address)


def check_executor(text: str, backend: str, trace: bool, what: str = "runs") -> Executor:
    """The executor of a set of runs, refused in one line where it cannot take them."""
    ex = parse_executor(text)
    if ex.kind == "dask":
        import importlib.util

        # A private cluster's TLS certificates are made with cryptography.
        need = ("distributed", "cryptography") if not ex.address else ("distributed",)
        missing = [m for m in need if importlib.util.find_spec(m) is None]
        if missing:
            raise ConfigError(
                f"--executor {text} needs {' and '.join(missing)}, not installed here: "
                "pip install 'tartarus-py[cluster]'"
            )
    if ex.kind == "dask" and backend != "sim":
        raise ConfigError(
            "--executor dask takes sim runs: a zenoh run is a swarm of processes already "
            "(spread it over machines with --hosts)"
        )
    if ex.kind == "dask" and trace:
        raise ConfigError(
            "--trace with --executor dask: a trace is written beside the results, which only "
            "the sweep's own process writes; trace with --executor pool"
        )
    if ex.kind == "dask" and what != "runs":
        raise ConfigError(f"--executor dask takes {what}")
    return ex
