"""The error family (docs/architecture.md, "Errors"): whatever tartarus-py raises on purpose
derives from `TartarusError`; what the user wrote or can fix (a flag, a TOML key, an API
keyword, a results file, a plugin, a router out of reach) derives from `UserError`, which the
command line prints as one line and exit status 2. Anything else is a bug, with its
traceback."""

from __future__ import annotations

__all__ = ["TartarusError", "UserError", "one_line"]


class TartarusError(Exception):
    """An error tartarus-py raises on purpose (not a bug of its own)."""


class UserError(TartarusError, ValueError):
    """Something the user gave or can fix; its message is one line naming what they wrote
    (a ValueError too, as a bad value is)."""


def one_line(exc: BaseException) -> str:
    """An exception as one line: its message's first line, else its type's name (what a
    plugin's, a library's or a worker's error becomes in ours)."""
    if isinstance(exc, OSError) and exc.strerror:  # "No such file or directory: x.toml"
        return f"{exc.strerror}: {exc.filename}" if exc.filename else exc.strerror
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
