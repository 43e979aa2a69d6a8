"""Results as a pandas DataFrame (docs/results.md, "As a DataFrame"): one row per run, every
parameter a column, nested measures flattened to dotted names (`by_kind.controller.sends`).

pandas is an optional extra (`pip install 'tartarus-py[tables]'`): nothing else here needs
it, and importing this module does not import it.
"""

from __future__ import annotations

import gzip
import json
import zlib
from pathlib import Path
from typing import Any

from tartarus_py.results.store import ResultsError, one_per_run, read_runs

__all__ = ["load", "rows_of"]

# What every row of either kind holds (an emulation's or a learning run's, docs/results.md).
_IDENTITY = ("run", "seed")


def _read_gz(path: Path) -> list[dict[str, Any]]:
    """A study's runs.jsonl.gz (study/report.py): its lines, each a row with its condition."""
    rows = []
    try:
        with gzip.open(path, "rb") as fh:
            for number, line in enumerate(fh, 1):
                try:
                    row = json.loads(line)
                except (ValueError, RecursionError):
                    row = None
                if not isinstance(row, dict) or not all(k in row for k in _IDENTITY):
                    raise ResultsError(f"{str(path)!r} line {number} is not a results row")
                rows.append(row)
    except (OSError, EOFError, zlib.error) as exc:  # not gzip, cut short, or corrupt
        raise ResultsError(f"{str(path)!r} cannot be read: {exc}") from None
    return rows


def _run_key(row: dict[str, Any]) -> tuple:
    # as the sweeps key their runs (experiments/orgate/runs.py, experiments/robots/runs.py)
    if "scenario" in row:
        return (row.get("controller"), row["run"])
    return (row.get("nodes"), row.get("scheme"), row.get("ipkts"), row["run"])


def _runs(path: Path) -> list[dict[str, Any]]:
    """A runs.jsonl's rows, one per run as its sweep reads them (a run made again on resume
    leaves its old row in the file)."""
    try:
        return one_per_run(read_runs(path, _IDENTITY), _run_key)
    except OSError as exc:
        raise ResultsError(f"{str(path)!r} cannot be read: {exc.strerror or exc}") from None


def rows_of(path: str | Path) -> list[dict[str, Any]]:
    """Every run under `path`, a row each: a results folder (its runs.jsonl, one row per run
    as the sweep reads it), a study folder (its runs.jsonl.gz, else each condition's folder
    under runs/, named in a `folder` column), or one runs.jsonl or runs.jsonl.gz file."""
    p = Path(path)
    if p.is_file():
        return _read_gz(p) if p.name.endswith(".gz") else _runs(p)
    if not p.is_dir():
        raise ResultsError(f"{str(path)!r} is neither a results folder nor a runs file")
    if (p / "runs.jsonl").is_file():
        return _runs(p / "runs.jsonl")
    if (p / "runs.jsonl.gz").is_file():
        return _read_gz(p / "runs.jsonl.gz")
    parts = sorted(d for d in (p / "runs").glob("*") if (d / "runs.jsonl").is_file())
    if not parts:
        raise ResultsError(f"{str(path)!r} holds no runs.jsonl, runs.jsonl.gz or runs/*/runs.jsonl")
    return [{**row, "folder": d.name} for d in parts for row in _runs(d / "runs.jsonl")]


def load(path: str | Path) -> Any:
    """The runs under `path` (see `rows_of`) as a pandas DataFrame: one row per run, in the
    file's order, and a column per field; a nested mapping's fields become dotted columns
    (`by_kind.controller.sends`, `rejected.mac`, `test.on.light_reached`), absent ones NaN;
    lists (`curve`, `dead_nodes`, `robots_detail`) stay lists in their cell."""
    try:
        import pandas as pd
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "tartarus_py.load needs pandas, not installed here: pip install 'tartarus-py[tables]'"
        ) from None
    rows = rows_of(path)
    if not rows:
        return pd.DataFrame()
    return pd.json_normalize(rows, sep=".")
