"""Trace files: one run's trace as a compressed NumPy archive (docs/traces.md).

A trace file is an `.npz` holding one array per column of `core.trace.GROUPS`, the topology
epochs as an edge list with offsets, and `meta`, a JSON object stored as bytes: the format
name and version, the run's identity, parameters and node count. It holds numbers only, so it
is read with `allow_pickle=False`; a file of another format, another version, or one that
fails to parse is a `TraceError` with one line.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tartarus_py.core.errors import UserError
from tartarus_py.core.trace import (
    FLOAT_COLUMNS,
    FORMAT,
    GROUPS,
    VERSION,
    RunTrace,
    out_of_range,
)
from tartarus_py.results.store import atomic

__all__ = ["TraceError", "TraceFile", "read_trace", "write_trace"]

# Times and positions are stored as float32 (about 7 digits: 1e-4 of an iteration at t = 2000,
# 0.1 mm in a 2 m arena); ids as int32; kinds, flags and fan-outs as the smallest that holds them.
_SMALL = {"send_kind": np.int8, "recv_kind": np.int8, "solved_state": np.int8,
          "send_bcast": np.int8,
          "pose_light": np.int8, "send_fanout": np.int32, "pose_hold": np.int16,
          "puck_i": np.int16}  # fmt: skip


class TraceError(UserError):
    """A trace file that cannot be read (one line for the user)."""


@dataclass
class TraceFile:
    """A trace as read back: `meta` (format, version, run, nodes, kinds...), every column as a
    NumPy array, the epochs' start times and edges."""

    meta: dict[str, Any]
    cols: dict[str, np.ndarray]
    epoch_t: np.ndarray  # (E,) start of each epoch
    epoch_edges: list[np.ndarray]  # epoch k's edges, an (M_k, 2) array of node ids (i < j)

    @property
    def nodes(self) -> int:
        return int(self.meta["nodes"])

    def epoch_at(self, t: float) -> int:
        """The epoch in force at time t."""
        return max(0, int(np.searchsorted(self.epoch_t, t, side="right")) - 1)


def write_trace(path: Path, trace: RunTrace, meta: dict[str, Any]) -> Path:
    """Write `trace` with `meta` (the run's identity and parameters, the writer's `tartarus`
    version) to `path` atomically."""
    arrays: dict[str, np.ndarray] = {}
    part = trace.part
    for cols in GROUPS.values():
        for c in cols:
            dtype = np.float32 if c in FLOAT_COLUMNS else _SMALL.get(c, np.int32)
            arrays[c] = np.asarray(getattr(part, c), dtype=dtype)
    starts, edges, at = [], [], [0]
    for start, adj in trace.epochs:
        starts.append(start)
        for i, nbrs in enumerate(adj):
            edges.extend((i, j) for j in nbrs if i < j)
        at.append(len(edges))
    arrays["epoch_t"] = np.asarray(starts, dtype=np.float64)
    arrays["epoch_edges"] = np.asarray(edges, dtype=np.int32).reshape(-1, 2)
    arrays["epoch_at"] = np.asarray(at, dtype=np.int64)
    head = {"format": FORMAT, "version": VERSION, **meta}
    head["lost"] = list(trace.lost)
    arrays["meta"] = np.frombuffer(json.dumps(head, sort_keys=True).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    # What np.savez_compressed writes, at zlib's fastest level: about 20 % bigger than its
    # level 6, written in a third of the time (an 80-node b-cast run: 0.04 s, not 0.11 s).
    deflate = zipfile.ZIP_DEFLATED
    with atomic(path) as tmp, zipfile.ZipFile(tmp, "w", deflate, compresslevel=1) as z:
        for name, arr in arrays.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, arr, allow_pickle=False)
    return path


TRACE_MAX = 256 << 20
"""The most bytes a trace file's arrays may hold once inflated (256 MiB: an N = 1000 run's
trace is a few MB). A file that would inflate beyond it is refused before it is read."""
NODES_MAX = 1_000_000


def _members_fit(path: str | Path) -> None:
    """Every member of the .npz is an array whose header's shape fits its declared size, and
    the sizes sum to at most TRACE_MAX: a small file cannot make the reader allocate
    gigabytes (zip members and .npy headers both state sizes before any data)."""
    total = 0
    with zipfile.ZipFile(path) as zf:
        for info in zf.infolist():
            total += info.file_size
            if total > TRACE_MAX:
                raise ValueError(f"it would inflate to more than {TRACE_MAX >> 20} MiB")
            with zf.open(info) as fh:
                major, _ = np.lib.format.read_magic(fh)
                read = {1: np.lib.format.read_array_header_1_0}.get(
                    major, np.lib.format.read_array_header_2_0
                )
                shape, _, dtype = read(fh)
                count = 1
                for d in shape:
                    count *= d
                if count * dtype.itemsize > info.file_size:
                    raise ValueError(f"its member {info.filename!r} claims more than it holds")


def read_trace(path: str | Path) -> TraceFile:
    """The trace in `path`; TraceError if it is missing, not a trace, or of another version."""
    where = str(path)
    try:
        _members_fit(path)
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise TraceError(f"{where!r}: no such trace file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise TraceError(f"{where!r} is not a trace file ({exc})") from None
    try:
        meta = json.loads(data.pop("meta").tobytes())
    except (KeyError, ValueError):
        raise TraceError(f"{where!r} is not a trace file (it has no readable meta)") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TraceError(f"{where!r} is not a {FORMAT} file")
    if meta.get("version") != VERSION:
        raise TraceError(
            f"{where!r} is a trace of format version {meta.get('version')!r} (written by "
            f"tartarus {meta.get('tartarus', '?')}); this tartarus reads version {VERSION}"
        )
    try:
        cols = {c: data[c] for cols in GROUPS.values() for c in cols}
        for group, names in GROUPS.items():
            if len({len(cols[c]) for c in names}) > 1:
                raise ValueError(f"its {group} columns differ in length")
        at, edges = data["epoch_at"], data["epoch_edges"]
        epoch_t = data["epoch_t"]
        if (
            len(at) != len(epoch_t) + 1
            or edges.ndim != 2
            or (at[-1] if len(at) else 0) != len(edges)
        ):
            raise ValueError("its epochs do not add up")
        nodes = int(meta["nodes"])
        if not 1 <= nodes <= NODES_MAX:
            raise ValueError(f"it names {nodes} nodes (1..{NODES_MAX})")
        bad = out_of_range(cols, nodes, len(meta.get("kinds", [])))
        if bad is None and len(edges) and (edges.min() < 0 or edges.max() >= nodes):
            bad = "epoch_edges"
        if bad is not None:
            raise ValueError(f"its {bad} column holds a value out of range")
    except (KeyError, ValueError, TypeError) as exc:
        raise TraceError(f"{where!r} is a damaged trace file ({exc})") from None
    split = [edges[at[k] : at[k + 1]] for k in range(len(epoch_t))]
    return TraceFile(meta, cols, epoch_t, split)
