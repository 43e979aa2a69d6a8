"""Bounds on JSON-like values a node reports: what a results row may carry from a sender that
may be hostile (docs/zenoh.md, "Frames and identities").

A node's `result` ends up in runs.jsonl, so it must be something `json.dumps` writes as valid
JSON without recursing deep: strings, finite numbers within 2**53, booleans, None, and lists
and string-keyed dicts of them, nested at most MAX_DEPTH deep, MAX_ITEMS values in all. The
walk is iterative: a value nested thousands deep is refused, never a RecursionError.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MAX_DEPTH", "MAX_ITEMS", "MAX_TEXT", "json_problem"]

MAX_DEPTH = 16
"""The deepest nesting a result may have (a robot's is 4: robot, repertoire, antibody, paratope)."""
MAX_ITEMS = 2_000_000
"""Values in one result at most (a long S3 run's event log is about 10^5)."""
MAX_TEXT = 10_000
"""Characters in one string at most."""
_EXACT = 2**53  # beyond it a JSON reader may not read the integer back exactly


def json_problem(value: Any, *, depth: int = MAX_DEPTH, items: int = MAX_ITEMS) -> str | None:
    """Why `value` is not a bounded JSON-like value (one short phrase with its path), or None."""
    # Entries are (value, depth, parent entry, key): a path is spelt out only for a refusal.
    stack: list[tuple[Any, int, Any, Any]] = [(value, 0, None, "$")]
    seen = 0
    while stack:
        entry = stack.pop()
        v, d = entry[0], entry[1]
        if isinstance(v, dict):
            kids: Any = v.items()
            if any(not isinstance(k, str) or len(k) > 200 for k in v):
                return f"a key that is not a short string at {_path(entry)}"
        elif isinstance(v, (list, tuple)):
            kids = enumerate(v)
        else:
            problem = _scalar(v)
            if problem:
                return f"{problem} at {_path(entry)}"
            continue
        if d >= depth:
            return f"nested deeper than {depth} at {_path(entry)}"
        seen += len(v)
        if seen > items:
            return f"more than {items} values"
        for k, x in kids:
            if x is None or x is True or x is False or type(x) is int and -_EXACT <= x <= _EXACT:
                continue  # the common case, checked in place
            if type(x) is float and -_EXACT <= x <= _EXACT:  # NaN fails the comparison
                continue
            stack.append((x, d + 1, entry, k))
    return None


def _scalar(v: Any) -> str | None:
    if v is None or isinstance(v, bool):
        return None
    if isinstance(v, int):
        return None if abs(v) <= _EXACT else "an integer beyond 2**53"
    if isinstance(v, float):
        finite = math.isfinite(v) and abs(v) <= _EXACT
        return None if finite else "a number that is not finite or beyond 2**53"
    if isinstance(v, str):
        return None if len(v) <= MAX_TEXT else f"a string over {MAX_TEXT} characters"
    return f"a {type(v).__name__}"


def _path(entry: tuple[Any, int, Any, Any]) -> str:
    """Where an entry's value sits in the whole, as `$.robot.test[2]`."""
    parts = []
    while entry[2] is not None:
        key = entry[3]
        parts.append(f"[{key}]" if isinstance(key, int) else f".{key}")
        entry = entry[2]
    return "$" + "".join(reversed(parts))
