"""Imported last by the zenoh launcher's forkserver preload: warm up, then freeze.

Every node process is forked from the forkserver, so whatever is initialised here once is
shared by all of them (the experiments' own warm-up is the caller's preload module, imported
before this one). Then `gc.freeze()` (Python docs: call it "before a POSIX fork()") keeps each
child's first garbage collection from writing to every inherited object, which would turn
shared pages into private copies: CPU at start-up and memory (PSS) for nothing.
"""

import gc
from collections import Counter

from tartarus_py.backends.zenoh.control import Channels, Status


def _warm() -> None:
    plane = Channels(b"w" * 32, 0)
    status = Status(node=0, t=0.0, solved=False, residents=0, done=False)
    plane.open("status", plane.seal("status", status), Counter(), 0)


_warm()
gc.collect()
gc.freeze()
