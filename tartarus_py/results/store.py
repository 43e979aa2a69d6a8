"""runs.jsonl: one JSON object per line per run, appended as runs finish.

A line is written whole and flushed before the next run is recorded, so an interrupted sweep
leaves complete lines; a torn last line (a killed process, a full disk) is cut off on resume.
Any other line that is not a results row (edited by hand) is a `ResultsError` naming it, as
is a write that fails (a full disk): one line for the user, and nothing written is lost.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from tartarus_py.core.errors import UserError

__all__ = [
    "LEARN_REQUIRED",
    "REQUIRED",
    "ResultsError",
    "RunWriter",
    "atomic",
    "inside",
    "open_append",
    "save_data",
    "save_figure",
    "save_figures",
    "complete_rows",
    "one_per_run",
    "read_runs",
    "repair",
]


class ResultsError(UserError):
    """A results file that cannot be read or written as it should (one line for the user)."""


REQUIRED = ("nodes", "scheme", "ipkts", "run", "seed", "gamma", "eta", "censored")
LEARN_REQUIRED = ("scenario", "controller", "run", "seed", "antibodies", "test")


def read_runs(path: str | Path, required: tuple[str, ...] = REQUIRED) -> list[dict[str, Any]]:
    """Every row of a runs.jsonl file (a torn last line left out); a row must hold the
    `required` keys (default: an emulation row's). Raises ResultsError on any other line."""
    rows = []
    with open(path, "rb") as fh:
        for number, line in enumerate(fh, 1):
            if not line.endswith(b"\n"):
                break
            try:
                row = json.loads(line)
            except (ValueError, RecursionError):  # a line nested thousands deep, too
                row = None
            if not isinstance(row, dict) or not all(k in row for k in required):
                raise ResultsError(
                    f"{str(path)!r} line {number} is not a results row (edited by hand?): "
                    "correct or delete that line"
                )
            rows.append(row)
    return rows


def one_per_run(rows: list[dict[str, Any]], key: Any) -> list[dict[str, Any]]:
    """One row per run (`key(row)` names it): its first complete row, else its last. A run
    that did not complete as planned is made again on resume, and its old row stays."""
    seen: dict[Any, dict[str, Any]] = {}
    for row in rows:
        old = seen.get(key(row))
        if old is None or not old.get("complete", True):
            seen[key(row)] = row
    return list(seen.values())


def complete_rows(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], int]:
    """(the rows of runs that completed as planned, how many did not); docs/results.md,
    `complete`. Rows written before the field existed count as complete."""
    kept = [r for r in rows if r.get("complete", True)]
    return kept, len(rows) - len(kept)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_umask()  # what open() would give a new file here


def _link(path: Path) -> ResultsError:
    return ResultsError(
        f"{str(path)!r} is a link: results are written only inside their folder, never "
        "through a link; remove it"
    )


def inside(path: str | Path) -> Path:
    """`path` (a file or folder a command writes in a results folder), refused in one line if
    it is a link: a planted link must not send results, or a truncation, elsewhere."""
    p = Path(path)
    if p.is_symlink():
        raise _link(p)
    return p


def open_append(path: str | Path) -> IO[str]:
    """`path` opened to append text, created if missing, never through a link (O_NOFOLLOW)."""
    p = Path(path)
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        fd = os.open(p, flags, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise _link(p) from None
        raise ResultsError(f"cannot write {str(p)!r}: {exc.strerror}") from None
    return open(fd, "a", encoding="utf-8")  # noqa: SIM115 - the caller closes it


@contextlib.contextmanager
def atomic(path: str | Path) -> Iterator[Path]:
    """A temporary path beside `path` to write to; it replaces `path` only once written, so a
    reader never sees half a file. The temporary file is made new with a random name
    (O_EXCL), and the rename replaces a link at `path` rather than writing through it: a
    link planted in a results folder keeps its target's bytes."""
    target = Path(path)
    try:
        fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise ResultsError(f"cannot write {str(target)!r}: {exc.strerror}") from None
    try:
        os.fchmod(fd, _FILE_MODE)  # mkstemp makes it 0600: a results file is as any other
    finally:
        os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:
        raise ResultsError(f"cannot write {str(target)!r}: {exc.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)


def repair(path: str | Path) -> None:
    """Cut a torn last line off, so that appending starts on a fresh line."""
    p = inside(path)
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
        self.path = str(path)
        self._fh: IO[str] = open_append(path)

    def write(self, row: dict[str, Any]) -> None:
        self.write_nosync(row)
        self.sync()

    def write_nosync(self, row: dict[str, Any]) -> None:
        """Append a row without syncing (many small records; `sync()` after the batch)."""
        try:
            self._fh.write(json.dumps(row, separators=(",", ":")) + "\n")
        except OSError as exc:
            self._failed(exc)

    def sync(self) -> None:
        try:
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        # A torn line is cut off when the file is next opened (`repair`): the row is not
        # counted as written, so the run is made again, never recorded twice.
        raise ResultsError(
            f"cannot write {self.path!r}: {exc.strerror}; the runs written before are kept"
        ) from None

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError:  # buffered bytes a full disk refused: already reported by a write
            pass

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def save_data(rows: list[dict[str, Any]], path: Path) -> Path:
    """What a figure draws, as a CSV beside it (`<stem>.csv`), so that a reader can redraw it:
    one column per key, in the order keys first appear; lists are written as JSON."""
    fields = list(dict.fromkeys(k for r in rows for k in r))
    with atomic(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(
                {
                    k: json.dumps(v) if isinstance(v, list | tuple | dict) else v
                    for k, v in r.items()
                }
            )
    return path


def save_figure(fig: Any, path: Path, dpi: int | None = None) -> Path:
    """Save a matplotlib figure atomically, in the format its suffix names."""
    with atomic(path) as tmp:
        fig.savefig(tmp, format=path.suffix[1:], dpi=dpi or "figure")
    return path


def save_figures(fig: Any, paths: list[Path], png_dpi: int = 150) -> list[Path]:
    """Save one figure in several formats (PNG at `png_dpi`, the others at the figure's).

    The layout is worked out once, by the first save: constrained layout is dpi-independent
    and took a third of `tartarus plot`'s time per format, so the later saves keep its
    positions (the figure's layout engine is switched off after the first)."""
    for i, path in enumerate(paths):
        save_figure(fig, path, dpi=png_dpi if path.suffix == ".png" else None)
        if i == 0:
            fig.set_layout_engine("none")
    return paths
