"""`tartarus plot` of the default sweep's folder (issue 24: within 3 s), this tree against
another checkout of tartarus-py in turn, through farm-bench.

    python bench/bench_plot.py --before /path/to/old/site   # a `pip install --target` of it

Makes the default sweep once into a temporary folder (`tartarus emulate`, defaults), copies it
for each side, and runs `farm-bench --vs` on the two plot commands; prints its ratios. Without
--before, the yardstick is `tartarus --version` (the interpreter and the CLI's start-up).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

_RUN = (
    "import sys\n"
    "tree, folder = sys.argv[1], sys.argv[2]\n"
    "if tree != 'editable':  # another checkout, installed with pip install --target TREE\n"
    "    sys.meta_path[:] = [f for f in sys.meta_path if 'ditable' not in type(f).__name__\n"
    "                        and 'ditable' not in getattr(f, '__name__', '')]\n"
    "    sys.path.insert(0, tree)\n"
    "from tartarus_py.cli import main\n"
    "raise SystemExit(main(['plot', folder]))\n"
)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="the site folder of another tartarus-py to compare with")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        subprocess.run(
            [sys.executable, "-m", "tartarus_py", "emulate", "--quiet", "--out", str(t / "a")],
            check=True,
            capture_output=True,
        )
        shutil.copytree(t / "a", t / "b")
        (t / "run.py").write_text(_RUN)
        a = f"{sys.executable} {t / 'run.py'} editable {t / 'a'}"
        if args.before:
            b = f"{sys.executable} {t / 'run.py'} {args.before} {t / 'b'}"
        else:
            b = f"{sys.executable} -m tartarus_py --version"
        out = subprocess.run(
            ["farm-bench", "-n", str(args.runs), "--timeout", "600", "--vs", b, "--", *a.split()],
            capture_output=True,
            text=True,
        )
        print(out.stdout + out.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
