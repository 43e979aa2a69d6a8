"""What each worker of a Dask LocalCluster started for a sweep runs first (cluster.py): Ctrl-C
is the sweep's. The terminal sends SIGINT to its whole foreground process group, workers
included; as the pool's workers do (workers.py), these ignore it and are ended by the sweep."""

from __future__ import annotations

import signal
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Dask's preload hook, in the worker's process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
