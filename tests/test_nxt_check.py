"""`tartarus nxt-check` (scenarios/nxt_check.py, cli/nxt_check.py) through the unmodified
nxt-python against the emulated brick: a healthy brick is ready, each problem is one line and
exit status 1, a device that is not a brick is one line and exit status 2."""

import pytest
from test_nxt_body import Emulator

from tartarus_py.cli import main


@pytest.mark.slow
def test_a_healthy_brick_is_ready_and_its_figures_are_printed(capsys):
    e = Emulator()
    try:
        assert main(["nxt-check", "--device", e.path]) == 0
    finally:
        e.close()
    out = capsys.readouterr().out
    assert "firmware 1.31, battery 8000 mV, sleeps after 10 min" in out
    assert "left B +" in out and "right C +" in out and "deg/s" in out
    assert "use --period 0.1" in out and out.rstrip().endswith("ready for a run")
    # The firmware's arithmetic, measured: without a reset the two limits add up.
    line = next(x for x in out.splitlines() if "tacho limits" in x)
    adds, resets = (int(w) for w in line.split() if w.isdigit() and int(w) not in (0, 30, 180))
    assert adds >= 200 and resets < 180, line


@pytest.mark.slow
def test_each_problem_is_one_line_and_status_1(capsys):
    e = Emulator(missing=(3,))  # no colour sensor on S4
    try:
        assert main(["nxt-check", "--device", e.path, "--no-motors"]) == 1
    finally:
        e.close()
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "tartarus nxt-check: sensors: S4: no colour sensor answers (nothing there, or an NXT "
        "1.0 light sensor)"
    ], err


def test_a_device_that_is_not_a_brick_is_one_line_and_status_2(capsys, tmp_path):
    assert main(["nxt-check", "--device", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such device file" in err
    assert main(["nxt-check", "--device", "bt:12"]) == 2
    assert "six hex pairs" in capsys.readouterr().err
