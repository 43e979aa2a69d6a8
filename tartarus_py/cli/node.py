"""`tartarus node` (one node process of a zenoh run: what the launcher starts, what a robot or
another machine runs), `tartarus router` (a router for swarms across machines; chained with
--connect) and `tartarus host` (a machine's host agent, which starts the node processes a
controller run with --hosts assigns to it: tartarus_py/backends/zenoh/hostagent.py)."""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import signal
import socket
import tempfile
import threading
from typing import Any

from tartarus_py.cli.common import add_fields, config_flag, config_values
from tartarus_py.config import LEARN_CONFIG_FIELDS, ZENOH_FIELDS, ConfigError, zenoh_from_mapping
from tartarus_py.config.commands import HostConfig, NodeConfig, RouterConfig, from_values

__all__ = ["add_parsers"]

_ZENOH_TABLE = {f.name: f for f in ZENOH_FIELDS}
_BODY = tuple(
    f
    for f in LEARN_CONFIG_FIELDS
    if f.name in ("body", "nxt_device", "nxt_sensors", "nxt_speed", "time_scale")
)
_NODE = dataclasses.fields(NodeConfig)
# Each command's flags and TOML keys: its own fields, a node's body, the zenoh settings.
_NODE_TABLE = {**_ZENOH_TABLE, **{f.name: f for f in (*_BODY, *_NODE)}}
_ROUTER_TABLE = {**_ZENOH_TABLE, **{f.name: f for f in dataclasses.fields(RouterConfig)}}
_HOST_TABLE = {**_ZENOH_TABLE, **{f.name: f for f in dataclasses.fields(HostConfig)}}


def _own(cls: type, args: argparse.Namespace, table: dict[str, Any]) -> Any:
    """The command's own parameters (`cls`), from --config's file and the flags given."""
    given = config_values(args, table)
    mine = {f.name for f in dataclasses.fields(cls)}
    return from_values(cls, {k: v for k, v in given.items() if k in mine})


def add_parsers(sub: Any) -> None:
    node = sub.add_parser(
        "node",
        help="join a zenoh run as one of its nodes (a robot, or a node on another machine)",
        description="Join the zenoh router at --connect and take part in a run: the run's "
        "controller gives this node its id (unless --id), its experiment and every "
        "parameter; the node runs until the controller stops the run. Without --run it "
        "joins the one run that waits for nodes. Needs the swarm key (--swarm-key-file or "
        "$TARTARUS_SWARM_KEY).",
    )
    add_fields(node, _NODE)
    # A joining robot's body, by the fields `tartarus learn` defines it with (one definition:
    # a body plugin installed here is a --body choice as it is for learn).
    add_fields(node.add_argument_group("a learning robot's body (tartarus learn runs)"), _BODY)
    config_flag(node)
    add_fields(node.add_argument_group("zenoh"), ZENOH_FIELDS)
    node.set_defaults(func=run_node)

    router = sub.add_parser(
        "router",
        help="run a zenoh router for swarms across machines",
        description="Run a zenoh router on --listen (with the authentication, TLS and access "
        "rules of the config file) until Ctrl-C or SIGTERM; print where it listens.",
    )
    config_flag(router)
    add_fields(router.add_argument_group("zenoh"), ZENOH_FIELDS)
    add_fields(router, dataclasses.fields(RouterConfig))
    router.set_defaults(func=run_router)

    host = sub.add_parser(
        "host",
        help="offer this machine's slots to a zenoh run started with --hosts",
        description="Join the router at --connect (this machine's own, chained to the "
        "controller's with `tartarus router --connect`) and offer --slots node processes "
        "until a controller started with --hosts takes this host; then start the nodes it "
        "assigns, run after run, until Ctrl-C or SIGTERM. Needs the swarm key "
        "(--swarm-key-file or $TARTARUS_SWARM_KEY).",
    )
    add_fields(host, dataclasses.fields(HostConfig))
    config_flag(host)
    add_fields(host.add_argument_group("zenoh"), ZENOH_FIELDS)
    host.set_defaults(func=run_host)


def _swarm_key(z: Any, who: str) -> bytes:
    """The swarm key `who` (a node, a host) cannot run without, or a one-line error."""
    from tartarus_py.backends.zenoh.session import ZenohError, swarm_key

    try:
        key = swarm_key(z)
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
    if key is None:
        raise ConfigError(f"{who} needs the swarm key: --swarm-key-file or $TARTARUS_SWARM_KEY")
    return key


def _body(args: argparse.Namespace) -> Any:
    """The body flags given (and --config's), checked as `tartarus learn` checks them."""
    from tartarus_py.config import learn_from_mapping

    given = config_values(args, _NODE_TABLE)
    cfg = learn_from_mapping({f.name: given[f.name] for f in _BODY if f.name in given})
    if cfg.body == "emulated-nxt":
        raise ConfigError(
            "--body emulated-nxt: a node that joins drives its own arena (sim), a brick (nxt: "
            "start `tartarus nxt-emulator` and give --nxt-device PATH) or a body plugin"
        )
    return cfg


def run_node(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.accounts import node_account, node_password
    from tartarus_py.backends.zenoh.keys import valid_run_id
    from tartarus_py.backends.zenoh.process import NodeArgs
    from tartarus_py.backends.zenoh.process import main as node_main
    from tartarus_py.experiments import resolve

    z = zenoh_from_mapping(config_values(args, _NODE_TABLE))
    me = _own(NodeConfig, args, _NODE_TABLE)
    if not z.connect:
        raise ConfigError(
            "tartarus node needs --connect ENDPOINT (the router of the run to join); to train "
            "one robot on its own: tartarus learn --body nxt --nxt-device PATH"
        )
    if me.run and not valid_run_id(me.run):
        raise ConfigError(f"--run {me.run!r} is not a run id")
    body = _body(args)
    key = _swarm_key(z, "a node")
    local = {"body": body.body, "device": body.nxt_device, "time_scale": body.time_scale}
    local["sensors"] = body.nxt_sensors
    if body.nxt_speed is not None:
        local["speed"] = body.nxt_speed
    user, password = z.user, z.password
    if not user and z.node_password and me.id >= 0:
        # Its own account from the node master password (a machine trusted with it).
        user = node_account(z, me.id)
        password = node_password(z.node_password, user)
    return node_main(
        NodeArgs(
            z.connect,
            me.run,
            me.id,
            key,
            resolve,
            z,
            user,
            password,
            local,
            launched=False,
            out=me.out,
        )
    )


def run_router(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.session import (
        ZenohError,
        open_session,
        router_config,
        router_locators,
    )

    z = zenoh_from_mapping(config_values(args, _ROUTER_TABLE))
    accounts = _own(RouterConfig, args, _ROUTER_TABLE).node_accounts
    if accounts and not z.node_password:
        raise ConfigError("--node-accounts needs --node-password (or --node-password-file)")
    private = tempfile.mkdtemp(prefix="tartarus-router-")  # mode 700: the users file
    try:
        session = open_session(router_config(z, accounts, private))
    except ZenohError as exc:
        shutil.rmtree(private, ignore_errors=True)
        raise ConfigError(str(exc)) from None
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        joined = f", joining {z.connect}" if z.connect else ""
        locators = " ".join(router_locators(session))
        print(f"tartarus router: listening on {locators}{joined}", flush=True)
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
        shutil.rmtree(private, ignore_errors=True)
    return 0


def run_host(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.hostagent import HostAgent
    from tartarus_py.backends.zenoh.hosts import valid_host_name
    from tartarus_py.backends.zenoh.session import ZenohError
    from tartarus_py.experiments import resolve
    from tartarus_py.experiments.sweep import PRELOAD

    z = zenoh_from_mapping(config_values(args, _HOST_TABLE))
    me = _own(HostConfig, args, _HOST_TABLE)
    if not z.connect:
        raise ConfigError("tartarus host needs --connect ENDPOINT (this machine's router)")
    slots = me.slots or os.cpu_count() or 1
    name = me.name or socket.gethostname().split(".")[0]
    if not valid_host_name(name):
        raise ConfigError(f"--name {name!r}: 1-64 letters, digits, '.', '_' or '-'")
    key = _swarm_key(z, "a host")
    try:
        return HostAgent(z, name, slots, key, resolve, PRELOAD).serve()
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
