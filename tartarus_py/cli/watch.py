"""`tartarus watch --connect ENDPOINT`: a live dashboard of a zenoh run, served on localhost.

It opens a client session at the run's router (with --user/--password: an observer account,
which the router's rules let listen to the controller's snapshots and nothing else), hears
the snapshots (backends/zenoh/watch.py), keeps the state of the page (analysis/dashboard.py)
and serves the page and its state over HTTP on --http-host:--http-port until Ctrl-C or
SIGTERM. It only listens: it declares no publisher, no queryable, no token.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import signal
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from tartarus_py.cli.common import add_fields, config_flag, config_values
from tartarus_py.config import ZENOH_FIELDS, ConfigError, zenoh_from_mapping

__all__ = ["add_parser"]

_ZENOH_TABLE = {f.name: f for f in ZENOH_FIELDS}


def add_parser(sub: Any) -> None:
    w = sub.add_parser(
        "watch",
        help="a live dashboard of a zenoh run, in the browser",
        description="Join the zenoh router at --connect as an observer and serve a live page "
        "of the run it carries (topology, iPkts, fraction solved, messages per second, dead "
        "and hung nodes, progress) on http://--http-host:--http-port/, until Ctrl-C.",
    )
    w.add_argument("--run", default="", help="follow only this run id (default: the latest)")
    w.add_argument("--http-host", default="127.0.0.1", help="where the page is served")
    w.add_argument("--http-port", type=int, default=8750, help="its port (0: a free one, printed)")
    config_flag(w)
    add_fields(w.add_argument_group("zenoh"), ZENOH_FIELDS)
    w.set_defaults(func=run)


CONNECTIONS = 32  # at most this many at once: more are closed at once, not given a thread
_TIMEOUT_S = 10.0  # a connection that sends nothing this long is closed


def _host_ok(header: str | None, served: str) -> bool:
    """Whether a request's Host names this server by address (an IP literal, `localhost`, or
    --http-host): a page of another site that rebinds its DNS name to 127.0.0.1 sends its
    own name, and is refused, so it cannot read /state."""
    if not header:
        return False
    host = header.rsplit(":", 1)[0] if not header.endswith("]") else header
    host = host.strip("[]").lower()
    if host in ("localhost", served.lower()):
        return True
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, addr: tuple[str, int], state: Any, page: bytes) -> None:
        self.state = state
        self.page = page
        self.slots = threading.BoundedSemaphore(CONNECTIONS)
        super().__init__(addr, _Handler)

    def process_request(self, request: Any, client_address: Any) -> None:
        if not self.slots.acquire(blocking=False):  # a flood of connections: no thread each
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self.slots.release()
            raise

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self.slots.release()


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    timeout = _TIMEOUT_S

    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        if not _host_ok(self.headers.get("Host"), str(self.server.server_address[0])):
            self.send_error(403, "this page is served to its own address only")
            return
        path = self.path.split("?", 1)[0]
        if path == "/":
            body, kind = self.server.page, "text/html; charset=utf-8"
        elif path == "/state":
            body, kind = self.server.state(), "application/json"
        else:
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args: Any) -> None:  # the page asks four times a second: quiet
        pass


def run(args: argparse.Namespace) -> int:
    import msgspec

    from tartarus_py.analysis.dashboard import Dashboard
    from tartarus_py.analysis.page import dashboard_page
    from tartarus_py.backends.zenoh.session import (
        ZenohError,
        client_config,
        direct,
        open_session,
    )
    from tartarus_py.backends.zenoh.watch import decode

    z = zenoh_from_mapping(config_values(args, _ZENOH_TABLE))
    if not z.connect:
        raise ConfigError("tartarus watch needs --connect ENDPOINT (the router of the run)")
    if not 0 <= args.http_port <= 65535:
        raise ConfigError(f"--http-port {args.http_port} is not a port (0..65535)")
    board, lock = Dashboard(args.run), threading.Lock()

    def heard(sample: Any) -> None:  # a zenoh thread
        try:
            snap = msgspec.structs.asdict(decode(sample.payload.to_bytes()))
        except ValueError:
            with lock:
                board.rejected += 1
            return
        with lock:
            if not board.feed(snap, time.monotonic()):
                board.rejected += 1

    def state() -> bytes:
        with lock:  # encoded under the lock: the curves are not appended to meanwhile
            return json.dumps({**board.state(), "rejected": board.rejected}).encode()

    try:
        server = _Server((args.http_host, args.http_port), state, dashboard_page().encode())
    except OSError as exc:
        raise ConfigError(
            f"cannot serve on {args.http_host}:{args.http_port}: {exc.strerror}"
        ) from None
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
            sub = session.declare_subscriber("tartarus/*/watch", direct(heard))
            serving = threading.Thread(target=server.serve_forever, daemon=True)
            serving.start()
            host, port = server.server_address[:2]
            print(f"tartarus watch: http://{host}:{port}/ (Ctrl-C ends)", flush=True)
            try:
                while not stop.wait(0.2):
                    pass
            except KeyboardInterrupt:
                pass
            server.shutdown()
            serving.join(5)
            sub.undeclare()
        finally:
            session.close()
    finally:
        server.server_close()
        signal.signal(signal.SIGTERM, previous)
    return 0
