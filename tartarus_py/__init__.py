"""tartarus-py: distributed embodied evolution of robot swarms (docs/architecture.md).

The Python API (docs/api.md): `emulate` and `learn` make one run and return its results row;
`sweep` and `learn_sweep` make a set of runs, as `tartarus emulate` and `tartarus learn` do,
and return their rows; `load` reads results back as a pandas DataFrame. Parameters are
keywords named as the command line's flags.
"""

from tartarus_py._version import __version__
from tartarus_py.api import emulate, learn, learn_sweep, load, sweep

__all__ = ["__version__", "emulate", "learn", "learn_sweep", "load", "sweep"]
