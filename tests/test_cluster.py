"""experiments/cluster.py and config/executor.py: sets of runs on Dask distributed, a
LocalCluster or a real `dask scheduler` with `dask worker`s on loopback: the same rows as the
pool, a killed worker's runs made elsewhere and written once, and a cluster that cannot make
the runs refused in one line before any run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import certificates, cli, ctrl_c_after_rows, marked_processes

from tartarus_py.config import ConfigError, SweepConfig
from tartarus_py.config.executor import Executor, parse_executor
from tartarus_py.experiments.rows import comparable

SMALL = ["--nodes", "12", "--schemes", "bcast,ipkt", "--ipkts", "2", "--iterations", "300"]


@pytest.mark.parametrize(
    "text, executor",
    [
        ("pool", Executor("pool")),
        ("dask", Executor("dask")),
        ("dask=tls://cluster.lab:8786", Executor("dask", "tls://cluster.lab:8786")),
        ("dask=tcp://127.0.0.1:8786", Executor("dask", "tcp://127.0.0.1:8786")),
        ("dask=tcp://[::1]:8786", Executor("dask", "tcp://[::1]:8786")),
    ],
)
def test_an_executor_is_pool_dask_or_a_scheduler_address(text, executor):
    assert parse_executor(text) == executor


@pytest.mark.parametrize(
    "text, said",
    [
        ("ray", "is not pool, dask or dask=tls://HOST:PORT"),
        ("dask=", "is not a scheduler address"),
        ("dask=cluster.lab:8786", "is not a scheduler address"),
        ("dask=tcp://127.0.0.1:99999", "is not a scheduler address"),
        ("dask=tcp://10.0.0.5:8786", "needs tls://"),  # Dask unpickles what reaches it
        ("dask=tcp://cluster.lab:8786", "needs tls://"),
    ],
)
def test_a_bad_executor_is_one_line_naming_the_flag(text, said):
    with pytest.raises(ConfigError, match=said) as got:
        parse_executor(text)
    assert str(got.value).startswith(f"--executor {text!r}") and "\n" not in str(got.value)


@pytest.mark.parametrize(
    "extra, said",
    [
        ({"backend": "zenoh"}, "takes sim runs"),
        ({"trace": True}, "--trace with --executor dask"),
    ],
)
def test_dask_takes_sim_runs_that_write_nothing_beside_the_results(extra, said):
    with pytest.raises(ConfigError, match=said):
        SweepConfig(executor="dask", **extra)


def test_dask_not_installed_is_one_line_saying_what_to_install(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    gone = lambda name, *a: None if name == "distributed" else real(name, *a)  # noqa: E731
    monkeypatch.setattr(importlib.util, "find_spec", gone)
    with pytest.raises(ConfigError, match=r"needs distributed, not installed here: pip install"):
        SweepConfig(executor="dask")
    assert SweepConfig(executor="pool").executor == "pool"


def test_a_bad_executor_on_the_command_line_exits_2_with_one_line(tmp_path):
    proc = cli("emulate", "--executor", "dask=tcp://10.1.2.3:8786", "--out", str(tmp_path / "o"))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.count("\n") == 1 and "--executor" in err, err
    assert not (tmp_path / "o").exists()


# --- on a cluster: the slow tier ----------------------------------------------------------


def _rows(out: Path) -> dict[tuple, dict]:
    rows = {}
    for line in (out / "runs.jsonl").read_text().splitlines():
        row = json.loads(line)
        key = (row["nodes"], row["scheme"], row["ipkts"], row["run"])
        assert key not in rows, f"run {key} written twice"
        rows[key] = comparable(row)
    return rows


def _emulate(out: Path, *extra: str, env=None) -> subprocess.Popen:
    return cli("emulate", *SMALL, "--quiet", "--out", str(out), *extra, env=env)


def _ok(proc: subprocess.Popen, timeout: float = 240) -> str:
    _, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err
    return err


@pytest.mark.slow
def test_a_local_dask_cluster_makes_the_pools_rows_and_resumes_them(tmp_path, marker):
    _, env = marker
    pool, dask = tmp_path / "pool", tmp_path / "dask"
    _ok(_emulate(pool, "--runs", "3", "--jobs", "2", env=env))
    _ok(_emulate(dask, "--runs", "2", "--jobs", "2", "--executor", "dask", env=env))
    # Resumed on the other executor: the folder's runs are kept, the missing one made.
    _ok(_emulate(dask, "--runs", "3", "--jobs", "2", env=env))
    assert _rows(dask) == _rows(pool) and len(_rows(pool)) == 6


API = """
import json, sys
from tartarus_py.api import learn_sweep
kw = dict(robots=2, iterations=6, scenario="s1", runs=2, tau=20, recovery=2, jobs=2)
kw |= dict(test_steps=20, test_episodes=1)
rows, _ = learn_sweep(sys.argv[1], executor=sys.argv[2], **kw)
print(json.dumps(rows))
"""


@pytest.mark.slow
def test_learning_runs_through_the_api_on_a_local_dask_cluster_match_the_pool(tmp_path, marker):
    """As a notebook or a script calls it (its own process: Dask's and multiprocessing's
    helpers end with it)."""
    _, env = marker
    got = {}
    for executor in ("pool", "dask"):
        proc = subprocess.run(
            [sys.executable, "-c", API, str(tmp_path / executor), executor],
            env=env, capture_output=True, text=True, timeout=240,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        rows = json.loads(proc.stdout)
        got[executor] = sorted(map(comparable, rows), key=lambda r: (r["controller"], r["run"]))
    assert got["dask"] == got["pool"] and len(got["pool"]) == 2


class _Cluster:
    """A real `dask scheduler` and `dask worker`s on loopback, no fixed port, no dashboard;
    every process ended by its PID."""

    def __init__(
        self, tmp: Path, env: dict, workers: int = 2, worker_code: str = "", tls: list[str] = ()
    ) -> None:
        self.env, self.procs = env, []
        file = tmp / "scheduler.json"
        proto = ["--protocol", "tls", *tls] if tls else []
        self.scheduler = self._start(
            ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(file), *proto]
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.2)  # written whole
        self.address = json.loads(file.read_text())["address"]
        self.workers = [
            self._start(
                ["worker", self.address, "--nthreads", "1", "--no-nanny", "--no-dashboard", *tls],
                worker_code,
            )
            for _ in range(workers)
        ]

    def _start(self, args: list[str], code: str = "") -> subprocess.Popen:
        # `python -m dask`, or with `code` first (a worker whose tartarus-py is not this one)
        run = f"{code}\nimport sys\nfrom dask.__main__ import main\nsys.argv[0] = 'dask'\nmain()"
        pre = [sys.executable, "-c", run] if code else [sys.executable, "-m", "dask"]
        proc = subprocess.Popen(
            [*pre, *args], env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        self.procs.append(proc)
        return proc

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs:
            try:
                proc.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()


@pytest.mark.slow
def test_a_worker_killed_mid_sweep_loses_no_run_and_writes_none_twice(tmp_path, marker):
    _, env = marker
    pool = tmp_path / "pool"
    longer = ["--runs", "6", "--until", "cap", "--iterations", "800"]  # runs of about 0.3 s
    _ok(_emulate(pool, *longer, "--jobs", "2", env=env))
    cluster = _Cluster(tmp_path, env)
    out = tmp_path / "dask"
    try:
        sweep = _emulate(out, *longer, "--executor", f"dask={cluster.address}", env=env)
        runs = out / "runs.jsonl"
        deadline = time.monotonic() + 120
        while not (runs.exists() and runs.read_text().count("\n") >= 2):
            assert time.monotonic() < deadline and sweep.poll() is None, sweep.stderr.read()
            time.sleep(0.05)
        assert sweep.poll() is None and runs.read_text().count("\n") < 10  # mid-sweep
        victim = cluster.workers[0]
        os.kill(victim.pid, signal.SIGKILL)  # mid-sweep: its runs are made on the other
        victim.wait(10)
        _ok(sweep)
    finally:
        cluster.close()
    done = _rows(out)
    assert len(done) == 12 and done == _rows(pool)


@pytest.mark.slow
@pytest.mark.parametrize(
    "code, said",
    [
        ("import tartarus_py._version as v; v.__version__ = '0.0.1'", "has tartarus-py 0.0.1"),
        ("import sys; sys.modules['tartarus_py'] = None", "cannot make the runs"),
    ],
)
def test_workers_that_cannot_make_the_runs_are_refused_in_one_line_before_any(
    tmp_path, marker, code, said
):
    _, env = marker
    cluster = _Cluster(tmp_path, env, workers=1, worker_code=code)
    out = tmp_path / "o"
    try:
        proc = _emulate(out, "--runs", "2", "--executor", f"dask={cluster.address}", env=env)
        _, err = proc.communicate(timeout=120)
    finally:
        cluster.close()
    assert proc.returncode == 2 and err.count("\n") == 1, err
    assert said in err and "the Dask worker at tcp://127.0.0.1:" in err, err
    assert not (out / "runs.jsonl").exists() or not (out / "runs.jsonl").read_text()


@pytest.mark.slow
def test_a_scheduler_nobody_runs_is_refused_in_one_line(tmp_path, marker):
    import socket

    _, env = marker
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _emulate(tmp_path / "o", "--executor", f"dask=tcp://127.0.0.1:{port}", env=env)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and err.count("\n") == 1, err
    assert "no Dask scheduler answers there" in err, err


@pytest.mark.slow
def test_a_cluster_on_mutual_tls_takes_the_sweep_and_refuses_a_client_without_certificates(
    tmp_path, marker
):
    """The way across machines (docs/scaling.md): a scheduler and its workers on tls:// with
    certificates of one CA, the sweep given its own through Dask's settings; a client that
    has none cannot even talk to it."""
    _, env = marker
    c = certificates(tmp_path)
    tls = ["--tls-ca-file", c["ca.pem"], "--tls-cert", c["cert.pem"], "--tls-key", c["key.pem"]]
    mine = {
        "DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION": "True",
        "DASK_DISTRIBUTED__COMM__TLS__CA_FILE": c["ca.pem"],
        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": c["cert.pem"],
        "DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY": c["key.pem"],
    }
    pool = tmp_path / "pool"
    _ok(_emulate(pool, "--runs", "2", "--jobs", "1", env=env))
    cluster = _Cluster(tmp_path, env, workers=1, tls=tls)
    try:
        assert cluster.address.startswith("tls://127.0.0.1:")
        where = f"dask={cluster.address}"
        out = tmp_path / "dask"
        _ok(_emulate(out, "--runs", "2", "--executor", where, env={**env, **mine}))
        said = []
        for settings in ({}, {**mine, "DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT": c["ca.pem"]}):
            stranger = _emulate(tmp_path / "x", "--runs", "2", "--executor", where,
                                env={**env, **settings})  # fmt: skip
            said.append(stranger.communicate(timeout=120)[1])
            assert stranger.returncode == 2 and said[-1].count("\n") == 1, said[-1]
    finally:
        cluster.close()
    assert _rows(out) == _rows(pool)
    assert "TLS settings give this client no ca-file, client.cert, client.key" in said[0]
    assert "no Dask scheduler answers there" in said[1]  # a certificate that is not its key's


@pytest.mark.slow
def test_ctrl_c_on_a_local_dask_cluster_leaves_complete_lines_and_no_process(tmp_path, marker):
    mark, env = marker
    out = tmp_path / "o"
    args = ["--nodes", "60", "--ipkts", "10%", "--jobs", "2", "--executor", "dask"]
    proc = cli("emulate", *args, "--runs", "20", "--quiet", "--out", str(out), env=env,
               start_new_session=True)  # fmt: skip
    runs = out / "runs.jsonl"
    err = ctrl_c_after_rows(proc, runs, 3, wait=90, end=30)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "resume" in err, err
    data = runs.read_bytes()
    first = [json.loads(line) for line in data.splitlines()]
    assert data.endswith(b"\n") and 3 <= len(first) < 40
    deadline = time.monotonic() + 15
    while set(marked_processes(mark)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert marked_processes(mark) == [], "Dask's processes survived Ctrl-C"
    # The same folder, fewer runs per cell (a shape-only change): what was written is kept.
    _ok(cli("emulate", *args, "--runs", "2", "--quiet", "--out", str(out), env=env))
    rows = [json.loads(line) for line in runs.read_text().splitlines()]
    assert rows[: len(first)] == first and len(_rows(out)) >= 4
