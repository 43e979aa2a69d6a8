"""`tartarus host`: a machine's host agent, which starts the node processes a controller run
with `--hosts` assigns to it (tartarus_py/backends/zenoh/hostagent.py)."""

from __future__ import annotations

import argparse
import socket
from typing import Any

from tartarus_py.cli.common import add_fields, config_flag, config_values
from tartarus_py.config import ZENOH_FIELDS, ConfigError, zenoh_from_mapping

__all__ = ["add_parsers"]

_ZENOH_TABLE = {f.name: f for f in ZENOH_FIELDS}


def add_parsers(sub: Any) -> None:
    host = sub.add_parser(
        "host",
        help="offer this machine's slots to a zenoh run started with --hosts",
        description="Join the router at --connect (this machine's own, chained to the "
        "controller's with `tartarus router --connect`) and offer --slots node processes "
        "until a controller started with --hosts takes this host; then start the nodes it "
        "assigns, run after run, until Ctrl-C or SIGTERM. Needs the swarm key "
        "(--swarm-key-file or $TARTARUS_SWARM_KEY).",
    )
    host.add_argument("--slots", type=int, required=True, help="node processes it may run")
    host.add_argument(
        "--name", default="", help="this host's name in the results (default: the hostname)"
    )
    config_flag(host)
    add_fields(host.add_argument_group("zenoh"), ZENOH_FIELDS)
    host.set_defaults(func=run_host)


def run_host(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.hostagent import HostAgent
    from tartarus_py.backends.zenoh.hosts import valid_host_name
    from tartarus_py.backends.zenoh.session import ZenohError, swarm_key
    from tartarus_py.experiments import resolve
    from tartarus_py.experiments.sweep import PRELOAD

    z = zenoh_from_mapping(config_values(args, _ZENOH_TABLE))
    if not z.connect:
        raise ConfigError("tartarus host needs --connect ENDPOINT (this machine's router)")
    if not 1 <= args.slots <= 100_000:
        raise ConfigError(f"--slots {args.slots} must be in 1..100000")
    name = args.name or socket.gethostname().split(".")[0]
    if not valid_host_name(name):
        raise ConfigError(f"--name {name!r}: 1-64 letters, digits, '.', '_' or '-'")
    try:
        key = swarm_key(z)
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
    if key is None:
        raise ConfigError("a host needs the swarm key: --swarm-key-file or $TARTARUS_SWARM_KEY")
    try:
        return HostAgent(z, name, args.slots, key, resolve, PRELOAD).serve()
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
