"""The Python API (tartarus_py/api.py), as a notebook uses it."""

import subprocess
import sys

import pytest
from conftest import spec

import tartarus_py
from tartarus_py.config import ConfigError
from tartarus_py.experiments.orgate.runs import run_one
from tartarus_py.experiments.rows import comparable


def test_one_emulation_is_the_sweeps_run():
    row = tartarus_py.emulate(nodes=12, scheme="ipkt", ipkts=2, run=1, iterations=40, until="cap")
    ref = run_one(spec(nodes=12, scheme="ipkt", ipkts=2, run=1, iterations=40, until="cap"))
    assert comparable(row) == comparable(ref)


def test_a_sweep_and_a_learning_run_return_their_rows(tmp_path):
    rows = tartarus_py.sweep(tmp_path / "o", nodes=(10,), runs=2, ipkts=("1",), jobs=1)
    assert [(r["scheme"], r["run"]) for r in rows] == [
        ("bcast", 0),
        ("bcast", 1),
        ("ipkt", 0),
        ("ipkt", 1),
    ]
    assert (tmp_path / "o" / "runs.jsonl").exists() and (tmp_path / "o" / "config.toml").exists()
    row, events = tartarus_py.learn(scenario="s1", robots=2, iterations=5, test_steps=20)
    assert row["robots"] == 2 and len(events) == 2 * 5


def test_bad_parameters_raise_the_clis_one_line_error_naming_the_keyword():
    with pytest.raises(ConfigError, match="^rewire_every: 0.0 is out of range"):
        tartarus_py.emulate(rewire_every=0)
    with pytest.raises(ConfigError, match="^scheme: unknown value 'ipkts'"):
        tartarus_py.emulate(scheme="ipkts")  # the CLI's flag is --schemes
    with pytest.raises(ConfigError, match="^schemes: unknown value 'ipkts'"):
        tartarus_py.sweep(schemes=("ipkts",))
    with pytest.raises(ConfigError, match="^robots: 0 is out of range"):
        tartarus_py.learn_sweep(robots=0)
    with pytest.raises(ConfigError, match="figures=True needs out="):
        tartarus_py.sweep(figures=True)
    with pytest.raises(ConfigError, match="^executor '--dask' is not pool"):  # a value: kept
        tartarus_py.sweep(executor="--dask")
    with pytest.raises(ConfigError, match="^schemes: emulate makes one run; give scheme="):
        tartarus_py.emulate(schemes=("bcast",))  # would be overridden without a word
    with pytest.raises(ConfigError, match="^runs: learn makes one run; give run="):
        tartarus_py.learn(runs=3)
    with pytest.raises(ConfigError, match="unknown parameter 'colour'"):
        tartarus_py.sweep(colour="red")
    with pytest.raises(ConfigError, match="one run has one controller"):
        tartarus_py.learn(controller="both")


@pytest.mark.slow
def test_importing_and_drawing_leave_matplotlibs_backend_alone(tmp_path):
    script = """
import sys, matplotlib
matplotlib.use("svg")
import tartarus_py
assert "matplotlib.pyplot" not in sys.modules
out = sys.argv[1]
tartarus_py.sweep(out + "/e", nodes=(8,), runs=1, jobs=1, figures=True)
tartarus_py.learn_sweep(
    out + "/l", scenario="s1", runs=1, iterations=3, test_steps=10, figures=True
)
print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
"""
    out = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert out.stdout.split() == ["svg", "False"], out.stderr


_SWEEP = """import tartarus_py
rows = tartarus_py.sweep(nodes=(8,), runs=1, jobs=2)
print(len(rows))
"""


@pytest.mark.slow
def test_the_api_sweeps_in_a_script_without_a_main_guard_from_stdin_and_from_c(tmp_path):
    # Before, each of the first two died: every worker ran the script (or '<stdin>') again.
    (tmp_path / "plain.py").write_text(_SWEEP)
    rows = str(len(tartarus_py.sweep(nodes=(8,), runs=1, jobs=1)))
    for argv, stdin in (
        ([str(tmp_path / "plain.py")], None),
        (["-"], _SWEEP),
        (["-c", _SWEEP], None),  # no __file__
    ):
        out = subprocess.run(
            [sys.executable, *argv], input=stdin, capture_output=True, text=True, timeout=120
        )
        assert out.returncode == 0 and out.stdout.split() == [rows], (argv, out.stderr)
        assert "Traceback" not in out.stderr, out.stderr


@pytest.mark.slow
def test_the_api_sweeps_in_a_jupyter_kernel(tmp_path):
    # A real IPython kernel (ipykernel, driven by jupyter_client as a notebook drives it),
    # on unix sockets in tmp_path; its process ends and is joined before the test does.
    from jupyter_client.manager import KernelManager

    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(tmp_path / "kernel"))
    km.start_kernel(cwd=str(tmp_path))
    kc = km.client()
    try:
        kc.start_channels()
        kc.wait_for_ready(timeout=60)
        out: list[str] = []

        def seen(msg):
            kind, content = msg["msg_type"], msg["content"]
            if kind == "stream":
                out.append(content["text"])
            elif kind == "error":
                out.append(f"{content['ename']}: {content['evalue']}")

        reply = kc.execute_interactive(_SWEEP, timeout=120, output_hook=seen)
    finally:
        kc.stop_channels()
        km.shutdown_kernel()  # asked to quit; killed and joined if it has not within 5 s
    rows = str(len(tartarus_py.sweep(nodes=(8,), runs=1, jobs=1)))
    assert reply["content"]["status"] == "ok" and "".join(out).split() == [rows], out
    assert not km.is_alive()


_OWN = """
import dataclasses, functools, multiprocessing
from tartarus_py.experiments.workers import run_parallel

def double(x):
    return 2 * x

@dataclasses.dataclass
class P:
    x: int

def times(lock, x):
    return 2 * x.x

{start}print(sorted(v for _, v in run_parallel(double, [1, 2, 3], 2)))
{start}print(sorted(run_parallel(repr, [P(1), P(2)], 2)))  # items of the script's own
{start}lock = multiprocessing.get_context("forkserver").Lock()  # pickles only as processes start
{start}print(sorted(v for _, v in run_parallel(functools.partial(times, lock), [P(3)], 2)))
"""


@pytest.mark.slow
def test_work_defined_in_the_script_runs_under_a_guard_and_says_why_without(tmp_path):
    guarded = tmp_path / "guarded.py"
    guarded.write_text(_OWN.format(start='if __name__ == "__main__":\n    '))
    out = subprocess.run([sys.executable, str(guarded)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "[2, 4, 6]", "[(0, 'P(x=1)'), (1, 'P(x=2)')]", "[6]",
    ], out.stdout  # fmt: skip
    plain = tmp_path / "plain.py"
    plain.write_text(_OWN.format(start=""))
    out = subprocess.run([sys.executable, str(plain)], capture_output=True, text=True, timeout=60)
    assert out.returncode != 0 and 'if __name__ == "__main__":' in out.stderr, out.stderr


def test_the_main_module_is_put_back_as_it_was():
    from tartarus_py.experiments.workers import _main_hidden

    main = sys.modules["__main__"]
    before = (main.__dict__.get("__file__"), main.__spec__)
    with _main_hidden(len) as runs_main:
        assert not runs_main and "__file__" not in main.__dict__ and main.__spec__ is None
    assert (main.__dict__.get("__file__"), main.__spec__) == before
