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
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import zenoh

from tartarus_py.backends.zenoh.accounts import (
    RELAY_PREFIX,
    node_account,
    node_acl,
    node_password,
    pack_account,
)
from tartarus_py.config import ConfigError, ZenohSettings
from tartarus_py.config.zenoh import private_file
from tartarus_py.core.errors import UserError, one_line

__all__ = [
    "ZenohError",
    "client_config",
    "direct",
    "open_session",
    "router_config",
    "router_locators",
]


WAIT_CLOSE_US = 500_000


class ZenohError(UserError):
    """A zenoh session could not be opened or used; the message is one line for the user."""


def _insert(conf: zenoh.Config, key: str, value: Any) -> None:
    conf.insert_json5(key, json.dumps(value))


def _base(mode: str) -> zenoh.Config:
    conf = zenoh.Config()
    _insert(conf, "mode", mode)
    _insert(conf, "scouting/multicast/enabled", False)
    _insert(conf, "scouting/gossip/enabled", False)
    _insert(conf, "scouting/delay", 0)
    # A receiver that stops reading (a SIGSTOPped node, a hung robot) blocks whoever sends to
    # it with BLOCK congestion control: zenoh waits 5 s by default before closing its link.
    # Half a second bounds what one hung node costs the others; it is then evicted
    # (liveness.py, HUNG_S) and the run goes on (docs/zenoh.md, "A hung node").
    _insert(
        conf, "transport/link/tx/queue/congestion_control/block/wait_before_close", WAIT_CLOSE_US
    )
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


def router_config(
    z: ZenohSettings,
    nodes: int = 0,
    users_dir: str = "",
    packs: Sequence[tuple[int, int]] = (),
    observers: Sequence[tuple[str, str]] = (),
) -> zenoh.Config:
    """A router listening on z.listen, with the authentication, TLS and ACL z asks for;
    `observers`: (user, password) accounts that may only listen (`--watch`).

    With a node master password (--node-password) and `nodes`, the router also holds the
    accounts `<node-user>-0` .. `-<nodes-1>`, and one `<node-user>-<first>..<last>` for each
    of `packs` (packed processes), their passwords derived from it (written, with the users
    of --users-file, to a private file in `users_dir`)."""
    conf = _base("router")
    listen = z.listen
    if listen == "private":
        if not users_dir:
            raise ZenohError("a private router needs a private folder for its socket")
        listen = f"unixsock-stream/{users_dir}/router.sock"
    _insert(conf, "listen/endpoints", [listen])
    _insert(conf, "listen/exit_on_failure", True)
    _insert(conf, "adminspace/enabled", True)  # to read back the real locator of port 0
    if z.connect:
        # A chain of routers, one per machine (`tartarus router --listen A --connect B`):
        # this one joins the router at B (retrying while it is away), and zenoh routes each
        # frame to the router of its receiver, so co-located nodes talk through their own.
        _insert(conf, "connect/endpoints", [z.connect])
        if z.user and z.password:  # its account at the router it joins
            _insert(conf, "transport/auth/usrpwd/user", z.user)
            _insert(conf, "transport/auth/usrpwd/password", z.password)
    lines: list[str] = []
    if z.users_file:
        users = _private(z.users_file, "--users-file")
        if not _users(users):
            raise ZenohError(f"--users-file {z.users_file!r} holds no user:password line")
        lines = [ln for ln in Path(users).read_text().splitlines() if ":" in ln]
    if nodes and z.node_password:
        accounts = [node_account(z, i) for i in range(nodes)]
        accounts += [pack_account(z, a, b) for a, b in packs if a != b]
        for account in accounts:
            lines.append(f"{account}:{node_password(z.node_password, account)}")
        lines += [f"{user}:{password}" for user, password in observers]
    if lines:
        if z.users_file and not (nodes and z.node_password):
            dictionary = str(Path(z.users_file).resolve())
        else:
            if not users_dir:
                raise ZenohError("node accounts need a private folder for the router's users")
            dictionary = str(Path(users_dir) / "users")
            fd = os.open(dictionary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write("\n".join(lines) + "\n")
        _insert(conf, "transport/auth/usrpwd/dictionary_file", dictionary)
    if z.connect and z.user and z.password and not lines:
        # zenoh checks a router's own clients against its dictionary once it has credentials
        # of its own: without one, every client would be refused.
        raise ZenohError(
            f"--connect {z.connect} --user {z.user}: a router that logs in where it connects "
            "checks its own clients' accounts too; give it --users-file (or --node-accounts)"
        )
    if z.connect and z.acl == "on":
        # zenoh names the client on each link, not the router this one joins: rules here
        # would deny that router's frames and cut this one off. Rules go on the router joined.
        raise ZenohError(
            f"--acl on with --connect {z.connect}: a chained router cannot tell the router it "
            "joins by account, so its rules would cut it off; put the rules on that router "
            f"and log in there as {RELAY_PREFIX}<name>"
        )
    if z.tls_cert or z.tls_key:
        if not (z.tls_cert and z.tls_key):
            raise ZenohError("TLS needs both --tls-cert and --tls-key")
        _insert(conf, "transport/link/tls/listen_certificate", _tls_pem(z.tls_cert, "--tls-cert"))
        _private(z.tls_key, "--tls-key")
        _insert(conf, "transport/link/tls/listen_private_key", _tls_pem(z.tls_key, "--tls-key"))
        if z.tls_root_ca:  # mutual TLS: a client must show a certificate this CA signed
            _insert(
                conf,
                "transport/link/tls/root_ca_certificate",
                _tls_pem(z.tls_root_ca, "--tls-root-ca"),
            )
            _insert(conf, "transport/link/tls/enable_mtls", True)
    if z.acl == "on":
        if not (lines and (z.user or nodes)):
            raise ZenohError(
                "--acl on needs accounts: --users-file and --user (the controller's name), "
                "or --node-password for per-node accounts"
            )
        names = [ln.split(":", 1)[0].strip() for ln in lines]
        _insert(conf, "access_control", node_acl(z.user, names, z.node_user or "node"))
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
    if endpoint.startswith("tls/") and (z.tls_cert or z.tls_key):
        # This client's own certificate, for a router that asks for one (mutual TLS).
        if not (z.tls_cert and z.tls_key):
            raise ZenohError("a client certificate needs both --tls-cert and --tls-key")
        _insert(conf, "transport/link/tls/connect_certificate", _tls_pem(z.tls_cert, "--tls-cert"))
        _private(z.tls_key, "--tls-key")
        _insert(conf, "transport/link/tls/connect_private_key", _tls_pem(z.tls_key, "--tls-key"))
        _insert(conf, "transport/link/tls/enable_mtls", True)
    return conf


def open_session(conf: zenoh.Config, *, joining: str = "") -> zenoh.Session:
    """zenoh.open, with its errors turned into one line (`joining`: the endpoint we connect to)."""
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises ZError, sometimes other exceptions from the config
        first = one_line(exc)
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
    if endpoint.startswith("unixsock-stream/"):
        try:
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                sock.settimeout(1.0)
                sock.connect(host_port)
                reachable = True
        except OSError:
            reachable = False
    elif port.isdigit():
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
