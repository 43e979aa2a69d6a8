"""What each worker of a Dask LocalCluster started for a sweep runs first (cluster.py): Ctrl-C
is the sweep's, and so is what the user is told. The terminal sends SIGINT to its whole
foreground process group, workers included; as the pool's workers do (workers.py), these
ignore it and are ended by the sweep. Dask's own logs stay quiet, errors too: a worker whose
scheduler closes first on Ctrl-C logs a traceback; what matters reaches the sweep as a task's
result or as WorkerDied."""

from __future__ import annotations

import logging
import signal
from typing import Any

__all__ = ["dask_setup"]


def dask_setup(worker: Any) -> None:
    """Dask's preload hook, in the worker's process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
