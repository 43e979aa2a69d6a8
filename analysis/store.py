"""runs.jsonl: one JSON object per line per run, appended as runs finish.

A line is written whole and flushed before the next run is recorded, so an interrupted sweep
leaves complete lines; a torn last line (a killed process, a full disk) is cut off on resume.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import IO, Any

__all__ = ["LEARN_REQUIRED", "REQUIRED", "RunWriter", "read_runs", "repair"]

REQUIRED = ("nodes", "scheme", "ipkts", "run", "seed", "gamma", "eta", "censored")
LEARN_REQUIRED = ("scenario", "controller", "run", "seed", "antibodies", "test")


def read_runs(path: str | Path, required: tuple[str, ...] = REQUIRED) -> list[dict[str, Any]]:
    """Every complete, well-formed row of a runs.jsonl file (torn or foreign lines skipped);
    a row must hold the `required` keys (default: an emulation row's)."""
    rows = []
    with open(path, "rb") as fh:
        for line in fh:
            if not line.endswith(b"\n"):
                break
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if isinstance(row, dict) and all(k in row for k in required):
                rows.append(row)
    return rows


def repair(path: str | Path) -> None:
    """Cut a torn last line off, so that appending starts on a fresh line."""
    p = Path(path)
    if not p.exists():
        return
    data = p.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(p, "r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


class RunWriter:
    """Appends rows to runs.jsonl, each flushed and synced before the next."""

    def __init__(self, path: str | Path) -> None:
        repair(path)
        self._fh: IO[str] = open(path, "a", encoding="utf-8")  # noqa: SIM115

    def write(self, row: dict[str, Any]) -> None:
        self._fh.write(json.dumps(row, separators=(",", ":")) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def write_nosync(self, row: dict[str, Any]) -> None:
        """Append a row without syncing (many small records; `sync()` after the batch)."""
        self._fh.write(json.dumps(row, separators=(",", ":")) + "\n")

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
