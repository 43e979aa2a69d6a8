"""The live page of zenoh runs: the controller's snapshots heard on a session, the page's
state (analysis/dashboard.py) and an HTTP server of both on localhost (docs/traces.md,
"Watching a zenoh run live"). `tartarus watch` serves it from a client session of its own;
`tartarus emulate|learn --watch` from the launcher's session, beside the runs it makes.
It only listens: one subscriber, no publisher, no queryable, no token.
"""

from __future__ import annotations

import ipaddress
import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from tartarus_py.config import ConfigError

__all__ = ["CONNECTIONS", "LivePage"]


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


class LivePage:
    """Serve the page of the runs whose snapshots `session` hears (`run`: only that one) on
    http://host:port/ until `close()`; port 0 picks a free one (`url` says which)."""

    def __init__(
        self, session: Any, host: str = "127.0.0.1", port: int = 8750, run: str = ""
    ) -> None:
        import msgspec

        from tartarus_py.analysis.dashboard import Dashboard
        from tartarus_py.analysis.page import dashboard_page
        from tartarus_py.backends.zenoh.session import direct
        from tartarus_py.backends.zenoh.watch import decode

        if not 0 <= port <= 65535:
            raise ConfigError(f"--http-port {port} is not a port (0..65535)")
        board, lock = Dashboard(run), threading.Lock()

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
            self.server = _Server((host, port), state, dashboard_page().encode())
        except OSError as exc:
            raise ConfigError(f"cannot serve on {host}:{port}: {exc.strerror}") from None
        try:
            self.sub = session.declare_subscriber("tartarus/*/watch", direct(heard))
        except BaseException:
            self.server.server_close()
            raise
        self.serving = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.serving.start()
        addr, bound = self.server.server_address[:2]
        self.url = f"http://{addr}:{bound}/"

    def close(self) -> None:
        """Stop serving and hearing (the session stays the caller's to close)."""
        self.server.shutdown()
        self.serving.join(5)
        self.server.server_close()
        try:
            self.sub.undeclare()
        except Exception:  # noqa: BLE001 - a session closed first has undeclared it
            pass
