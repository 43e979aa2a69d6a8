"""backends/reaper.py: one way to end processes, each joined within a bounded time, and the
forkserver ended with the command (issue 25: `tartarus emulate` returned while its forkserver
still ran, reparented to init). multiprocessing's own resource tracker lives as long as the
interpreter that starts it, so each case runs in an interpreter of its own."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

CASES = textwrap.dedent(
    """
    import json, multiprocessing as mp, os, signal, subprocess, sys, time
    from tartarus_py.backends.reaper import STEP_S, end, stop_forkserver

    def stubborn():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        time.sleep(60)

    def quick():
        pass

    def alive(pid):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    if __name__ == "__main__":
        ctx = mp.get_context("forkserver")
        a, b = ctx.Process(target=quick), ctx.Process(target=stubborn)
        never = ctx.Process(target=quick)
        a.start(); b.start()
        popen = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
        time.sleep(1.0)  # the stubborn one has set its handler
        t0 = time.monotonic()
        end([a, b, never, popen], 0.5)
        took = time.monotonic() - t0
        from multiprocessing import forkserver
        server = forkserver._forkserver._forkserver_pid
        was = alive(server)
        stop_forkserver()
        stop_forkserver()  # none running: nothing to do
        print(json.dumps({"codes": [a.exitcode, b.exitcode, popen.returncode], "took": took,
                          "budget": 0.5 + 2 * STEP_S + 1.0, "server": [was, alive(server)]}))
    """
)


def test_processes_of_either_kind_are_ended_and_joined_and_the_forkserver_reaped(tmp_path):
    script = tmp_path / "cases.py"
    script.write_text(CASES)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    assert got["codes"] == [0, -9, -15]  # ended by itself, SIGKILLed past SIGTERM, SIGTERMed
    assert got["took"] < got["budget"], got
    assert got["server"] == [True, False]  # it ran, and is gone (reaped: no zombie left)


@pytest.mark.slow
def test_a_sweep_leaves_no_process_behind_when_it_returns(tmp_path, marker):
    """The command's own process, once `main` returns: no child but multiprocessing's resource
    tracker (which the interpreter ends at exit), and no forkserver."""
    _, env = marker
    script = tmp_path / "sweep.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import json, sys
            sys.path.insert(0, {str(Path(__file__).parent)!r})
            from conftest import live_children
            from tartarus_py.cli import main

            code = main(["emulate", "--nodes", "20", "--runs", "2", "--quiet",
                         "--out", {str(tmp_path / "o")!r}])
            left = [open(f"/proc/{{c}}/cmdline").read() for c in live_children()]
            print(json.dumps({{"code": code, "left": left}}))
            """
        )
    )
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, env=env
    )
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout.splitlines()[-1])
    assert got["code"] == 0
    assert [c for c in got["left"] if "resource_tracker" not in c] == [], got["left"]
