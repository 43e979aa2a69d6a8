"""How zenoh sessions are opened and runs launched (docs/zenoh.md): router, credentials, TLS,
ACL, and the nodes that join a run from elsewhere."""

from __future__ import annotations

from dataclasses import dataclass

from tartarus_py.config.fields import check_fields, param

__all__ = ["ZenohSettings"]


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
        "tcp/127.0.0.1:0", "where a router started here listens (port 0: a free port)"
    )
    swarm_key_file: str = param(
        "",
        "file with the swarm key (hex, at least 32 digits); default: "
        "$TARTARUS_SWARM_KEY, else a fresh key per run",
    )
    user: str = param("", "zenoh user of this process (the launcher is the controller)")
    password: str = param("", "password of --user", secret=True)
    node_user: str = param(
        "", "zenoh user of the node processes the launcher starts (default: --user)"
    )
    node_password: str = param("", "password of --node-user (default: --password)", secret=True)
    users_file: str = param("", "router: a file of user:password lines; turns authentication on")
    tls_root_ca: str = param("", "TLS: certificate authority that signs the router's certificate")
    tls_cert: str = param("", "TLS: the router's certificate (PEM)")
    tls_key: str = param("", "TLS: the router's private key (PEM)")
    acl: str = param(
        "off",
        "router: 'on' lets only --user (the controller) publish topology and control keys",
        choices=("off", "on"),
    )
    launch_timeout: float = param(
        30.0,
        "zenoh backend: seconds to wait for every node to be alive",
        lo=0,
        lo_open=True,
        hi=3600,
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
