"""How zenoh sessions are opened and runs launched (docs/zenoh.md): router, credentials, TLS,
ACL, and the nodes that join a run from elsewhere."""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from tartarus_py.config.fields import ConfigError, check_fields, param

__all__ = ["ZenohSettings", "check_packing", "check_watch", "private_file"]


# A zenoh endpoint as these commands use it: protocol/host:port (an IPv6 host in brackets), or
# unixsock-stream/PATH; zenoh's own metadata (?...) and config (#...) may follow.
_ENDPOINT = re.compile(
    r"(?:(?:tcp|udp|tls|quic|ws)/(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(?P<port>[0-9]{1,5})"
    r"|unixsock-stream/[^?#\s]+)(?:[?#]\S*)?"
)


def check_endpoint(flag: str, endpoint: str) -> None:
    """A one-line ConfigError for an endpoint zenoh would refuse with a traceback (`garbage`)."""
    m = _ENDPOINT.fullmatch(endpoint)
    if m is None or (m["port"] is not None and int(m["port"]) > 65535):
        raise ConfigError(
            f"{flag} {endpoint!r} is not an endpoint: write protocol/host:port, e.g. "
            "tcp/127.0.0.1:7447 (tcp, udp, tls, quic, ws), or unixsock-stream/PATH"
        )


def private_file(path: str, flag: str) -> str:
    """The text of a file of secrets (a password, a key), refused if group or others may read
    it: such a file is as good as published."""
    p = Path(path)
    try:
        mode = p.stat().st_mode
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or "not text"
        raise ConfigError(f"{flag} {path!r} cannot be read: {reason}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(
            f"{flag} {path!r} is readable by group or others (mode {stat.S_IMODE(mode):o}): "
            f"chmod 600 {path}"
        )
    return text


@dataclass(frozen=True)
class ZenohSettings:
    """How zenoh sessions are opened and runs launched: the router, the credentials, TLS, ACL.

    Passwords are never written into results files.
    """

    connect: str = param(
        "",
        "join this zenoh router endpoint (e.g. tcp/192.168.1.5:7447) instead "
        "of starting one on loopback",
    )
    listen: str = param(
        "private",
        "where a router started here listens: 'private' (a unix socket in a folder only "
        "this user can enter) or an endpoint such as tcp/127.0.0.1:0 (port 0: a free port)",
    )
    swarm_key_file: str = param(
        "",
        "file with the swarm key (hex, at least 32 digits); default: "
        "$TARTARUS_SWARM_KEY, else a fresh key per run",
    )
    user: str = param("", "zenoh user of this process (the launcher is the controller)")
    password: str = param(
        "",
        "password of --user (visible to other users in `ps`: prefer --password-file or "
        "$TARTARUS_PASSWORD)",
        secret=True,
    )
    password_file: str = param(
        "", "file holding the password of --user (mode 600); default: $TARTARUS_PASSWORD"
    )
    node_user: str = param(
        "",
        "zenoh user of the node processes the launcher starts (default: --user); with node "
        "accounts, their prefix (<node-user>-<id>, default node-<id>)",
    )
    node_password: str = param(
        "",
        "password of --node-user (default: --password); with node accounts (--acl on), the "
        "master each node's own password is derived from",
        secret=True,
    )
    node_password_file: str = param(
        "",
        "file holding the password of --node-user (mode 600); default: $TARTARUS_NODE_PASSWORD",
    )
    users_file: str = param("", "router: a file of user:password lines; turns authentication on")
    tls_root_ca: str = param("", "TLS: certificate authority that signs the router's certificate")
    tls_cert: str = param("", "TLS: the router's certificate (PEM)")
    tls_key: str = param("", "TLS: the router's private key (PEM)")
    acl: str = param(
        "off",
        "router: 'on' denies all but what each account needs: --user (the controller) "
        "everything, node-<i> only its own keys (docs/zenoh.md); the launcher's own router "
        "has it on",
        choices=("off", "on"),
    )
    launch_timeout: float = param(
        30.0,
        "zenoh backend: seconds to wait for every node to be alive",
        lo=0,
        lo_open=True,
        hi=3600,
    )

    router_grace: float = param(
        60.0,
        "with --connect: seconds the controller waits for a router it has lost before it ends "
        "the run, marked incomplete (robots learn on through shorter outages)",
        lo=0,
        lo_open=True,
        hi=86400,
    )
    max_clock_skew: float = param(
        0.5,
        "a node whose wall clock is off the controller's by more than this many seconds "
        "(measured when it fetches the spec) is refused; 0: not checked",
        lo=0,
        hi=3600,
    )
    hosts: int = param(
        0,
        "with --connect: wait for this many host agents (`tartarus host --connect ENDPOINT "
        "--slots K` on each machine) and run every node on them",
        lo=0,
        hi=10_000,
    )
    nodes_per_process: int = param(
        1,
        "zenoh backend: nodes each node process hosts, over one zenoh session (docs/scaling.md, "
        "'Packed node processes'); 1, the default, is one OS process per node",
        lo=1,
        hi=1000,
    )
    cpu_parts: str = param(
        "off",
        "'on': each node process splits its CPU into logic, codec, zenoh and loop (results' "
        "cpu_parts_us; a system call per reading, so a little slower)",
        choices=("off", "on"),
    )
    join: int = param(
        0,
        "nodes that join the run from elsewhere (`tartarus node --connect ENDPOINT` on a robot "
        "or another machine): the launcher starts the others and waits --launch-timeout for these",
        lo=0,
        hi=1_000_000,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        if self.nodes_per_process > 1 and self.join:
            raise ConfigError(
                f"--nodes-per-process {self.nodes_per_process} with --join {self.join}: a node "
                "that joins from elsewhere is a process of its own; pack only launched nodes"
            )
        if self.nodes_per_process > 1 and self.connect and self.acl == "on" and not self.hosts:
            raise ConfigError(  # that router holds node-<i> accounts only (tartarus router)
                f"--nodes-per-process {self.nodes_per_process} with --connect and --acl on: the "
                "router there has no accounts for packed processes; pack on this launcher's "
                "own router, or on host agents (--hosts)"
            )
        if self.hosts and not self.connect:
            raise ConfigError("--hosts needs --connect ENDPOINT: the router the host agents reach")
        if self.connect:
            check_endpoint("--connect", self.connect)
        if self.listen and self.listen != "private":
            check_endpoint("--listen", self.listen)
        tls = [f for f in ("tls_root_ca", "tls_cert", "tls_key") if getattr(self, f)]
        for flag, endpoint in (("--connect", self.connect), ("--listen", self.listen)):
            if tls and endpoint and not endpoint.startswith("tls/"):
                if flag == "--listen" and (self.connect or not {"tls_cert", "tls_key"} & set(tls)):
                    # A client's CA (or, with --connect, its own mutual-TLS certificate)
                    # does not concern a router this process does not start.
                    continue
                raise ConfigError(
                    f"--{tls[0].replace('_', '-')} with {flag} {endpoint}: a TLS setting with a "
                    "non-TLS endpoint would mean plaintext; use a tls/ endpoint"
                )
        # Passwords from a file or the environment rather than the command line (docs/zenoh.md).
        for name, env in (
            ("password", "TARTARUS_PASSWORD"),
            ("node_password", "TARTARUS_NODE_PASSWORD"),
        ):
            path = getattr(self, f"{name}_file")
            if path:
                value = private_file(path, f"--{name.replace('_', '-')}-file").strip()
                object.__setattr__(self, name, value)
            elif not getattr(self, name) and os.environ.get(env):
                object.__setattr__(self, name, os.environ[env])


def check_watch(port: int | None, backend: str) -> None:
    """--watch: the live page of zenoh runs (a sim sweep has no live run to watch)."""
    if port is not None and backend != "zenoh":
        raise ConfigError(
            "--watch needs --backend zenoh (sim runs in virtual time; see a sim run with "
            "--trace and tartarus replay)"
        )


def check_packing(z: ZenohSettings, backend: str, sizes: tuple[int, ...], flag: str) -> None:
    """--nodes-per-process K: on the zenoh backend only, and at most the smallest run's nodes
    (`sizes`, given by `flag`)."""
    k = z.nodes_per_process
    if k == 1:
        return
    if backend != "zenoh":
        raise ConfigError(
            f"--nodes-per-process {k} needs --backend zenoh (it packs node processes)"
        )
    small = min(sizes, default=0)
    if k > small:
        raise ConfigError(
            f"--nodes-per-process {k} is above the {small} nodes of the smallest run "
            f"({flag} {small})"
        )
