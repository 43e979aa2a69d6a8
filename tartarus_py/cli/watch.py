"""`tartarus watch --connect ENDPOINT`: a live dashboard of a zenoh run, served on localhost.

It opens a client session at the run's router (with --user/--password: an observer account,
which the router's rules let listen to the controller's snapshots and nothing else) and
serves the live page (backends/zenoh/livepage.py) on --http-host:--http-port until Ctrl-C or
SIGTERM. It only listens: it declares no publisher, no queryable, no token.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import threading
from typing import Any

from tartarus_py.cli.common import add_fields, config_flag, config_values
from tartarus_py.config import ZENOH_FIELDS, ConfigError, zenoh_from_mapping
from tartarus_py.config.commands import WatchConfig, from_values

__all__ = ["add_parser"]

_OWN = {f.name: f for f in dataclasses.fields(WatchConfig)}
_TABLE = {**{f.name: f for f in ZENOH_FIELDS}, **_OWN}  # its flags and --config's keys


def add_parser(sub: Any) -> None:
    w = sub.add_parser(
        "watch",
        help="a live dashboard of a zenoh run, in the browser",
        description="Join the zenoh router at --connect as an observer and serve a live page "
        "of the run it carries (topology, iPkts, fraction solved, messages per second, dead "
        "and hung nodes, progress) on http://--http-host:--http-port/, until Ctrl-C.",
    )
    add_fields(w, dataclasses.fields(WatchConfig))
    config_flag(w)
    add_fields(w.add_argument_group("zenoh"), ZENOH_FIELDS)
    w.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh.livepage import LivePage
    from tartarus_py.backends.zenoh.session import ZenohError, client_config, open_session

    z = zenoh_from_mapping(config_values(args, _TABLE))
    w = from_values(
        WatchConfig, {k: v for k, v in config_values(args, _TABLE).items() if k in _OWN}
    )
    if not z.connect:
        raise ConfigError("tartarus watch needs --connect ENDPOINT (the router of the run)")
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        try:
            session = open_session(
                client_config(z, z.connect, user=z.user, password=z.password, reconnect=True),
                joining=z.connect,
            )
        except ZenohError as exc:
            raise ConfigError(str(exc)) from None
        try:
            page = LivePage(session, w.http_host, w.http_port, w.run)
            print(f"tartarus watch: {page.url} (Ctrl-C ends)", flush=True)
            try:
                while not stop.wait(0.2):
                    pass
            except KeyboardInterrupt:
                pass
            page.close()
        finally:
            session.close()
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0
