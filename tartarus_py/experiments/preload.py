"""Imported once by the forkservers that start worker and node processes, before they fork.

Every child is forked from the forkserver, so what is imported and initialised here once is
shared by all of them: both experiments' modules, msgspec's compiled schemas, numpy's seeding
machinery, the iPkt program sources, an arena. A zenoh launcher imports its own warm-up module
after this one, which ends with `gc.freeze()` (tartarus_py/backends/zenoh/warm.py).
"""

from tartarus_py.config import LearnParams
from tartarus_py.core.seeds import RunSeeds
from tartarus_py.experiments.orgate.experiment import OrGateSharing, RunSpec
from tartarus_py.experiments.orgate.runs import run_one  # noqa: F401 - what workers run
from tartarus_py.experiments.robots.experiment import LearningRobots, LearnSpec
from tartarus_py.experiments.robots.runs import run_learn  # noqa: F401 - what workers run
from tartarus_py.ipm.messages import Hello


def _warm() -> None:
    exp = OrGateSharing(RunSpec.make(2, "ipkt", 1, programs=()))
    exp = OrGateSharing.decode(exp.encode())
    codec = exp.wire.codec(b"w" * 32)
    exp.build_node(0, RunSeeds(1, 2), {})
    spec = LearnSpec.make(LearnParams(robots=2, sharing="ipkt"))
    robots = LearningRobots.decode(LearningRobots(spec).encode())
    robots.build_node(0, RunSeeds(1, 2), {}).close()
    codec.decode(codec.encode(0, Hello(seq=1)))


_warm()
