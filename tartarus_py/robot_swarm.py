"""A robot swarm on one machine (`tartarus learn --backend zenoh`): a zenoh router on a free
loopback port, and per robot one `tartarus node --body ...` process, each driving its own
emulated NXT brick through nxt-python (`--body emulated-nxt`) or an arena of its own, sharing
antibodies over the router: the paper's three-robot experiment without hardware.

Every child is a subprocess of this one (this process opens no zenoh session, so nothing
forks after a session is open); all are ended by PID and joined within a bounded time on
completion, error or Ctrl-C.
"""

from __future__ import annotations

import json
import os
import secrets
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from tartarus_py.config import LEARN_FIELDS, ConfigError, LearnConfig, learn_to_toml_mapping
from tartarus_py.learn import resolve

__all__ = ["run_swarm"]

_JOIN_S = 5.0


def _spawn(args: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "tartarus_py", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _first_line(proc: subprocess.Popen, what: str, timeout: float = 20.0) -> str:
    deadline = time.monotonic() + timeout
    import select

    while time.monotonic() < deadline:
        ready, _, _ = select.select([proc.stdout], [], [], 0.1)
        if ready:
            line = proc.stdout.readline().strip()
            if line:
                return line
        if proc.poll() is not None:
            err = (proc.stderr.read() or "").strip().splitlines()
            raise ConfigError(f"{what} exited: {err[-1] if err else proc.returncode}")
    raise ConfigError(f"{what} did not start within {timeout:g} s")


def _end(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + _JOIN_S
    for p in procs:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(1.0)
        for stream in (p.stdout, p.stderr):
            if stream is not None:
                stream.close()


def _flags(params: Any) -> list[str]:
    out = []
    for f in LEARN_FIELDS:
        v = getattr(params, f.name)
        if v is None or v == "":
            continue
        out += ["--" + f.name.replace("_", "-"), str(v)]
    return out


def run_swarm(cfg: LearnConfig, out: Path, timeout: float | None = None) -> list[dict[str, Any]]:
    """Run `cfg.runs` swarm runs one after another; return one result per robot and run."""
    p = cfg.params
    if p.controller == "both":
        raise ConfigError("--backend zenoh runs one controller: immune or single")
    params = resolve(p, p.controller)
    from tartarus_py.sweep import open_results

    open_results(out, learn_to_toml_mapping(cfg), ("runs", "out"))  # config.toml, resolved
    key = secrets.token_hex(32)
    env = {**os.environ, "TARTARUS_SWARM_KEY": key}
    results = []
    for run in range(cfg.runs):
        procs: list[subprocess.Popen] = []
        try:
            router = _spawn(["router", "--listen", "tcp/127.0.0.1:0"], env)
            procs.append(router)
            locator = _first_line(router, "the zenoh router").split()[-1]
            robots, workers = [], []
            for i in range(p.robots):
                seed = cfg.seed * 1_000_003 + run * 1009 + i
                body = ["--body", "sim"]
                if cfg.body == "emulated-nxt":
                    emu = _spawn(
                        ["nxt-emulator", "--seed", str(seed), "--time-scale", str(cfg.time_scale)],
                        env,
                    )
                    procs.append(emu)
                    body = ["--body", "nxt", "--nxt-device", _first_line(emu, "an NXT emulator")]
                rdir = out / f"run-{run}" / f"robot-{i}"
                robots.append(rdir)
                worker = _spawn(
                    [
                        "node",
                        "--id",
                        str(i),
                        *body,
                        "--connect",
                        locator,
                        "--swarm",
                        f"run{run}",
                        "--seed",
                        str(seed),
                        "--period",
                        str(cfg.period),
                        "--out",
                        str(rdir),
                        *_flags(params),
                    ],
                    env,
                )
                procs.append(worker)
                workers.append(worker)
            deadline = None if timeout is None else time.monotonic() + timeout
            for w in workers:
                left = None if deadline is None else max(0.1, deadline - time.monotonic())
                try:
                    w.wait(left)
                except subprocess.TimeoutExpired:
                    raise ConfigError(f"a robot did not finish within {timeout:g} s") from None
            for w, rdir in zip(workers, robots, strict=True):
                if w.returncode != 0:
                    err = (w.stderr.read() or "").strip().splitlines()
                    raise ConfigError(
                        f"robot {rdir.name} failed: {err[-1] if err else w.returncode}"
                    )
                result = json.loads((rdir / "result.json").read_text())
                result["run"] = run
                results.append(result)
        finally:
            _end(procs)
    (out / "swarm.json").write_text(json.dumps(results, indent=1))
    return results
