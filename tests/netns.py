"""Hosts for tests and benches: network namespaces joined by veth links, each with its own
address, and processes started in them whose output lines are read as they come. Everything a
`namespaces()` block makes is removed when it ends, every process in it killed."""

from __future__ import annotations

import os
import queue
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

__all__ = [
    "Lines",
    "hosted",
    "in_ns",
    "ip",
    "namespaces",
    "netns_reason",
    "router_in",
    "router_pids",
]


class Lines:
    """A process whose stdout lines are read as they come (`wait_for` one of them)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: queue.SimpleQueue = queue.SimpleQueue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_for(self, text: str, timeout: float = 60.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                if self.proc.poll() is not None and self.lines.empty():
                    break
                continue
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"no line with {text!r}: {self.seen} {self.proc.stderr.read()}")

    def end(self) -> tuple[int, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            _, err = self.proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        return self.proc.returncode, err


def ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)


def netns_reason() -> str | None:
    """Why network namespaces cannot be made here, or None."""
    if sys.platform != "linux" or shutil.which("ip") is None:
        return "needs Linux and iproute2's ip"
    if os.geteuid() != 0:
        return "making network namespaces needs root (CAP_SYS_ADMIN, CAP_NET_ADMIN)"
    probe = f"ttp{secrets.token_hex(3)}"
    made = ip("netns", "add", probe)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    ip("netns", "del", probe)
    return None


@contextmanager
def namespaces(hosts: int):
    """A controller namespace and `hosts` host namespaces, each joined to the controller's by
    a veth link (10.211.<i>.1 there, 10.211.<i>.2 in host i); all removed at the end, and
    every process left in them killed."""
    tag = secrets.token_hex(3)
    ctl = f"tt{tag}c"
    names = [f"tt{tag}h{i}" for i in range(1, hosts + 1)]
    made: list[str] = []
    try:
        for ns in (ctl, *names):
            assert ip("netns", "add", ns).returncode == 0
            made.append(ns)
            ip("-n", ns, "link", "set", "lo", "up")
        for i, ns in enumerate(names, 1):
            a, b = f"tt{tag}a{i}", f"tt{tag}b{i}"
            link = ip("link", "add", a, "netns", ctl, "type", "veth", "peer", b, "netns", ns)
            assert link.returncode == 0, link.stderr
            for where, dev, addr in ((ctl, a, f"10.211.{i}.1/30"), (ns, b, f"10.211.{i}.2/30")):
                ip("-n", where, "addr", "add", addr, "dev", dev)
                ip("-n", where, "link", "set", dev, "up")
        yield ctl, names
    finally:
        for ns in made:
            pids = ip("netns", "pids", ns).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except ProcessLookupError:
                    pass
            ip("netns", "del", ns)  # its veth ends go with it


def in_ns(ns: str, *args: str, env: dict[str, str]) -> subprocess.Popen:
    """`python -m tartarus_py ARGS` inside namespace `ns`, with text pipes."""
    return subprocess.Popen(
        ["ip", "netns", "exec", ns, sys.executable, "-m", "tartarus_py", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def router_in(ns: str, listen: str, env, *extra) -> tuple[Lines, list[str]]:
    """`tartarus router` inside `ns`, and the locators it prints."""
    r = Lines(in_ns(ns, "router", "--listen", listen, *extra, env=env))
    locators = r.wait_for("listening on").split("listening on ", 1)[1].split(",")[0].split()
    return r, locators


def router_pids(ns: str) -> list[int]:
    """PIDs of the routers running in `ns`."""
    out = []
    for pid in ip("netns", "pids", ns).stdout.split():
        try:
            cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
        except OSError:
            continue
        if b"router" in cmd:
            out.append(int(pid))
    return out


@contextmanager
def hosted(hosts: int, slots: int, env: dict[str, str]):
    """`hosts` namespaced machines, each with its router (on its own loopback, chained to the
    controller's over its veth link) and a host agent of `slots` slots; yields (controller's
    namespace, host namespaces, the controller's router endpoint there, the agents)."""
    from contextlib import ExitStack

    with ExitStack() as stack:
        ctl, names = stack.enter_context(namespaces(hosts))
        top, locs = router_in(ctl, "tcp/0.0.0.0:0", env)
        stack.callback(top.end)
        port = locs[0].rsplit(":", 1)[1]
        agents = []
        for i, ns in enumerate(names, 1):
            r, (local,) = router_in(
                ns, "tcp/127.0.0.1:0", env, "--connect", f"tcp/10.211.{i}.1:{port}"
            )
            stack.callback(r.end)
            agent = Lines(
                in_ns(ns, "host", "--connect", local, "--slots", str(slots), "--name", ns, env=env)
            )
            stack.callback(agent.end)
            agents.append(agent)
        yield ctl, names, f"tcp/127.0.0.1:{port}", agents
