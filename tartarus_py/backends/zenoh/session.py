"""Zenoh sessions, opened and configured in one place (docs/zenoh.md, "Pitfalls").

- Multicast and gossip scouting are off and the scouting delay is 0: a session only talks to
  the endpoints it is given, and opens at once.
- A router started here listens on `--listen` (port 0 = a free port); its real locator is
  read back from the zenoh admin space, so no port is ever fixed.
- Authentication (user/password), TLS and an access-control rule are set from ZenohSettings.
- Every zenoh error a user can cause becomes a `ZenohError` with one clear line.
"""

from __future__ import annotations

import json
import os
import re
import socket
from pathlib import Path
from typing import Any

import zenoh

from tartarus_py.config import ConfigError, ZenohSettings
from tartarus_py.config.zenoh import private_file

__all__ = [
    "ZenohError",
    "client_config",
    "direct",
    "open_session",
    "router_config",
    "router_locators",
]


class ZenohError(Exception):
    """A zenoh session could not be opened or used; the message is one line for the user."""


def _insert(conf: zenoh.Config, key: str, value: Any) -> None:
    conf.insert_json5(key, json.dumps(value))


def _base(mode: str) -> zenoh.Config:
    conf = zenoh.Config()
    _insert(conf, "mode", mode)
    _insert(conf, "scouting/multicast/enabled", False)
    _insert(conf, "scouting/gossip/enabled", False)
    _insert(conf, "scouting/delay", 0)
    return conf


def _readable(path: str, what: str) -> str:
    p = Path(path)
    if not p.is_file():
        raise ZenohError(f"{what} {path!r} does not exist")
    try:
        p.read_bytes()
    except OSError as exc:
        raise ZenohError(f"{what} {path!r} cannot be read: {exc.strerror}") from None
    return str(p.resolve())


def _private(path: str, what: str) -> str:
    """A readable file of secrets that only its owner may read (its absolute path)."""
    full = _readable(path, what)
    try:
        private_file(full, what)
    except ConfigError as exc:
        raise ZenohError(str(exc).replace(repr(full), repr(path))) from None
    return full


def _tls_pem(path: str, what: str) -> str:
    full = _readable(path, what)
    if b"-----BEGIN " not in Path(full).read_bytes():
        raise ZenohError(f"{what} {path!r} is not a PEM file")
    return full


def _users(path: str) -> list[str]:
    names = []
    for line in Path(path).read_text().splitlines():
        if line.strip() and ":" in line:
            names.append(line.split(":", 1)[0].strip())
    return names


def router_config(z: ZenohSettings) -> zenoh.Config:
    """A router listening on z.listen, with the authentication, TLS and ACL z asks for."""
    conf = _base("router")
    _insert(conf, "listen/endpoints", [z.listen])
    _insert(conf, "listen/exit_on_failure", True)
    _insert(conf, "adminspace/enabled", True)  # to read back the real locator of port 0
    if z.users_file:
        users = _private(z.users_file, "--users-file")
        if not _users(users):
            raise ZenohError(f"--users-file {z.users_file!r} holds no user:password line")
        _insert(conf, "transport/auth/usrpwd/dictionary_file", users)
    if z.tls_cert or z.tls_key:
        if not (z.tls_cert and z.tls_key):
            raise ZenohError("TLS needs both --tls-cert and --tls-key")
        _insert(conf, "transport/link/tls/listen_certificate", _tls_pem(z.tls_cert, "--tls-cert"))
        _private(z.tls_key, "--tls-key")
        _insert(conf, "transport/link/tls/listen_private_key", _tls_pem(z.tls_key, "--tls-key"))
    if z.acl == "on":
        if not (z.users_file and z.user):
            raise ZenohError("--acl on needs --users-file and --user (the controller's name)")
        others = [u for u in _users(z.users_file) if u != z.user]
        # Only the controller may put on topology and control keys; everything else is open.
        _insert(
            conf,
            "access_control",
            {
                "enabled": True,
                "default_permission": "allow",
                "rules": [
                    {
                        "id": "controller-only",
                        "messages": ["put", "delete"],
                        "flows": ["ingress"],  # what they send; they must still receive control
                        "permission": "deny",
                        "key_exprs": ["tartarus/*/topo", "tartarus/*/ctl"],
                    }
                ],
                "subjects": [{"id": "not-controller", "usernames": others or ["-"]}],
                "policies": [{"rules": ["controller-only"], "subjects": ["not-controller"]}],
            },
        )
    return conf


def client_config(
    z: ZenohSettings,
    endpoint: str,
    *,
    user: str = "",
    password: str = "",
    reconnect: bool = False,
) -> zenoh.Config:
    """A client session that joins the router at `endpoint`; with `reconnect`, one that keeps
    trying, quickly, while the router is away (zenoh re-declares what the session declared
    when it is back; docs/zenoh.md, "A router that goes away")."""
    conf = _base("client")
    _insert(conf, "connect/endpoints", [endpoint])
    _insert(conf, "connect/timeout_ms", 3000)
    if reconnect:
        _insert(
            conf,
            "connect/retry",
            {"period_init_ms": 200, "period_max_ms": 2000, "period_increase_factor": 2},
        )
    # Node frames are at most a few kB; zenoh's 64 kB default batches and receive buffers
    # cost a hundred node processes about a hundred MB for nothing (bench/bench_zenoh.py).
    _insert(conf, "transport/link/tx/batch_size", 8192)
    _insert(conf, "transport/link/rx/buffer_size", 16384)
    if user or password:
        _insert(conf, "transport/auth/usrpwd/user", user)
        _insert(conf, "transport/auth/usrpwd/password", password)
    if z.tls_root_ca:
        _insert(
            conf, "transport/link/tls/root_ca_certificate", _tls_pem(z.tls_root_ca, "--tls-root-ca")
        )
    return conf


def open_session(conf: zenoh.Config, *, joining: str = "") -> zenoh.Session:
    """zenoh.open, with its errors turned into one line (`joining`: the endpoint we connect to)."""
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises ZError, sometimes other exceptions from the config
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        first = re.sub(r" at /\S+", "", first)  # zenoh appends its Rust source locations
        if joining:
            raise ZenohError(_join_problem(joining, first)) from None
        if "in use" in first.lower() or "address already" in first.lower():
            raise ZenohError(f"cannot listen: the address is already in use ({first})") from None
        raise ZenohError(f"zenoh could not start: {first}") from None


def _join_problem(endpoint: str, detail: str) -> str:
    host_port = endpoint.split("/", 1)[-1].split("?")[0]
    host, _, port = host_port.rpartition(":")
    reachable = False
    if port.isdigit():
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=1.0):
                reachable = True
        except OSError:
            reachable = False
    if reachable:
        return (
            f"the zenoh router at {endpoint} refused this session (wrong user or "
            "password, or TLS settings that do not match)"
        )
    return f"cannot reach a zenoh router at {endpoint} ({detail})"


def direct(callback: Any) -> Any:
    """Run a zenoh callback on zenoh's own thread. zenoh-python's default gives every Python
    callback its own thread: one per subscriber, started at each declaration (11 ms each
    measured with a hundred node processes). Our callbacks only enqueue bytes."""
    try:
        return zenoh.handlers.Callback(callback, indirect=False)
    except TypeError:  # a zenoh-python without the (unstable) option
        return callback


def router_locators(session: zenoh.Session) -> list[str]:
    """The endpoints a router session really listens on (port 0 resolved), from its admin space."""
    for reply in session.get(f"@/{session.zid()}/router", timeout=5.0):
        if reply.ok is not None:
            return list(json.loads(reply.ok.payload.to_bytes()).get("locators", []))
    raise ZenohError("the zenoh router did not report where it listens")


def swarm_key(z: ZenohSettings) -> bytes | None:
    """The swarm key from --swarm-key-file or $TARTARUS_SWARM_KEY (hex), or None."""
    text = ""
    source = ""
    if z.swarm_key_file:
        source = f"--swarm-key-file {z.swarm_key_file!r}"
        try:
            text = private_file(z.swarm_key_file, "--swarm-key-file").strip()
        except ConfigError as exc:
            raise ZenohError(str(exc)) from None
    elif os.environ.get("TARTARUS_SWARM_KEY"):
        source, text = "$TARTARUS_SWARM_KEY", os.environ["TARTARUS_SWARM_KEY"].strip()
    if not source:
        return None
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise ZenohError(f"{source} is not hexadecimal") from None
    if len(key) < 16:
        raise ZenohError(f"{source} is too short (at least 32 hex digits)")
    return key
