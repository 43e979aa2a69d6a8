"""Imported last by the zenoh launcher's forkserver preload: warm up, then freeze.

Every node process is forked from the forkserver, so whatever is initialised here once is
shared by all of them: msgspec's compiled schemas, numpy's seeding machinery, the iPkt
program sources. Then `gc.freeze()` (Python docs: call it "before a POSIX fork()") keeps each
child's first garbage collection from writing to every inherited object, which would turn
shared pages into private copies: CPU at start-up and memory (PSS) for nothing.
"""

import gc

from tartarus_py.codec import Codec
from tartarus_py.config import RunParams, RunSpec
from tartarus_py.control import ControlEnvelope, Status
from tartarus_py.emulate import RunSeeds, build_node
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.messages import Hello


def _warm() -> None:
    key = b"w" * 32
    Codec(key).decode(Codec(key).encode(0, Hello(seq=1)))
    ctl = Codec(key, ControlEnvelope)
    ctl.decode(
        ctl.seal(ControlEnvelope(0, Status(node=0, t=0.0, solved=False, residents=0, done=False)))
    )
    spec = RunSpec(2, "ipkt", 1, 0, 0, 1, RunParams())
    build_node(spec, 0, RunSeeds(spec), ProgramRegistry.builtin())


_warm()
gc.collect()
gc.freeze()
