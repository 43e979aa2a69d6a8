"""The README's Quick start is what CI runs: two commands, the second one in .ci/run."""

import re
from pathlib import Path

import pytest

# Starts routers, node processes, CLI subprocesses or bricks: the slow tier (--full).
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent


def test_quick_start_has_two_commands_and_ci_runs_the_second():
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    commands = [line for line in block.splitlines() if line.strip()]
    assert len(commands) == 2
    assert "tartarus emulate" in commands[0] and "pytest" in commands[1]
    assert commands[1] in (ROOT / ".ci" / "run").read_text()


def test_the_readme_table_is_what_the_default_sweep_prints(tmp_path):
    """The README's results are the default sweep's, to the digit: any change that moves a
    figure of seed 0 (a byte of an iPkt's program, which travels in every migration) shows."""
    import subprocess
    import sys

    text = (ROOT / "README.md").read_text()
    section = text.split("## Results of the default sweep", 1)[1]
    expected = re.search(r"```\n(.*?)```", section, re.S).group(1).rstrip().splitlines()
    out = subprocess.run(
        [sys.executable, "-m", "tartarus_py", "emulate", "--quiet", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    ).stdout.splitlines()
    assert out[: len(expected)] == expected
