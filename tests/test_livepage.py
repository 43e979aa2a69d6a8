"""backends/zenoh/livepage.py's HTTP server, in-process: it answers only requests that name
it by address, and a flood of connections gets no thread each (issue 21: DNS rebinding read
/state, and one thread per connection had no limit)."""

import http.client
import socket
import threading
import time

import pytest

from tartarus_py.backends.zenoh.livepage import CONNECTIONS, _host_ok, _Server


@pytest.fixture
def server():
    srv = _Server(("127.0.0.1", 0), lambda: b'{"ok": 1}', b"<html></html>")
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()
    thread.join(5)


def _get(port, host):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    conn.request("GET", "/state", headers={"Host": host})
    res = conn.getresponse()
    body = res.read()
    conn.close()
    return res.status, body


def test_a_page_that_rebinds_its_name_to_loopback_cannot_read_the_state(server):
    port = server.server_address[1]
    assert _get(port, f"127.0.0.1:{port}") == (200, b'{"ok": 1}')
    assert _get(port, f"localhost:{port}")[0] == 200
    assert _get(port, f"evil.example:{port}")[0] == 403
    assert _get(port, "evil.example")[0] == 403
    assert _host_ok("[::1]:8750", "127.0.0.1") and _host_ok("10.0.0.5:80", "127.0.0.1")
    assert not _host_ok(None, "127.0.0.1") and not _host_ok("", "127.0.0.1")
    assert _host_ok("robot-lab:8750", "robot-lab")  # the name it was told to serve on


@pytest.mark.slow  # waits out idle connections' timeouts
def test_connections_beyond_the_bound_are_closed_not_given_threads(server):
    port = server.server_address[1]
    idle = [socket.create_connection(("127.0.0.1", port)) for _ in range(CONNECTIONS)]
    try:
        time.sleep(0.3)
        extra = socket.create_connection(("127.0.0.1", port), timeout=5)
        assert extra.recv(1) == b""  # closed at once
        extra.close()
        assert threading.active_count() <= CONNECTIONS + 8
    finally:
        for s in idle:
            s.close()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:  # the slots come back as the idle ones close
        try:
            if _get(port, f"127.0.0.1:{port}")[0] == 200:
                break
        except (ConnectionError, OSError):
            time.sleep(0.05)
    assert _get(port, f"127.0.0.1:{port}")[0] == 200
