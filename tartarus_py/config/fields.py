"""How a parameter is defined, once: name, default, meaning, valid range (docs/architecture.md,
"Config").

Every parameter is a dataclass field made by `param()`: its metadata hold the help text and the
valid range or choices. The CLI flag (``--rewire-every``), the TOML key (``rewire-every`` or
``rewire_every``) and the results field (``rewire_every``) are the same name. `convert` turns a
CLI string or TOML value into the field's type; `check_fields` validates a dataclass, raising a
one-line `ConfigError`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import field
from typing import Any

from tartarus_py.core.errors import UserError

__all__ = ["PERIOD_MAX_S", "ConfigError", "check_fields", "convert", "param"]


class ConfigError(UserError):
    """A parameter value or config file the user gave is not valid (one-line message)."""


def param(
    default: Any,
    help: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None,
    secret: bool = False,
    typ: type | None = None,
    axis: bool = False,
    const: Any = None,
) -> Any:
    """A parameter field. `choices` may be a function (values registered at run time);
    `typ` gives the type of a parameter whose default is None ("the scenario's value");
    `axis`: a sweep may take several values of it, each a variant of every run; `const`: the
    value of the bare flag (`--watch` alone), which may also be given a value."""
    meta = {
        "help": help,
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "choices": choices,
        "secret": secret,
        "type": typ,
        "axis": axis,
        "const": const,
    }
    # A secret never shows in a repr (a log line, a traceback, a notebook cell).
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta, repr=not secret)
    return field(default=default, metadata=meta, repr=not secret)


PERIOD_MAX_S = 3600.0  # the longest wall-clock iteration of a zenoh run, emulation or robots


def check_fields(obj: Any) -> None:
    """Validate every parameter field of a config dataclass (nested configs are their own)."""
    for f in dataclasses.fields(obj):
        if "help" not in f.metadata or dataclasses.is_dataclass(getattr(obj, f.name)):
            continue
        value = getattr(obj, f.name)
        for v in value if isinstance(value, tuple) else (value,):
            _check_value(f, v)


def _check_value(f: dataclasses.Field, v: Any) -> None:
    flag = "--" + f.name.replace("_", "-")
    m = f.metadata
    if v is None and m.get("type") is not None:
        return  # "use the scenario's default"
    if isinstance(f.default, bool):
        if not isinstance(v, bool):
            raise ConfigError(f"{flag}: expected true or false, got {v!r}")
        return
    if isinstance(v, bool):
        raise ConfigError(f"{flag}: expected a number, got {v!r}")
    if isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"{flag}: expected a finite number, got {v!r}")
    choices = m.get("choices")
    if callable(choices):
        choices = choices()
    if choices and v not in choices:
        raise ConfigError(f"{flag}: unknown value {v!r} (choose from {', '.join(choices)})")
    lo, hi = m.get("lo"), m.get("hi")
    if lo is not None and (v < lo or (m.get("lo_open") and v == lo)):
        rel = ">" if m.get("lo_open") else ">="
        raise ConfigError(f"{flag}: {v!r} is out of range (must be {rel} {lo:g})")
    if hi is not None and v > hi:
        raise ConfigError(f"{flag}: {v!r} is out of range (must be <= {hi:g})")


def _scalar_type(f: dataclasses.Field) -> type:
    if f.metadata.get("type") is not None:
        return f.metadata["type"]
    default = f.default
    if isinstance(default, tuple):
        default = default[0]
    return type(default)


def did_you_mean(key: str, known: Any) -> str:
    """The end of an unknown name's one-line error: `; did you mean 'runs'?` when a name of
    `known` is close to `key`, else nothing."""
    import difflib

    close = difflib.get_close_matches(key.replace("-", "_"), sorted(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def convert(name: str, raw: Any, table: dict[str, dataclasses.Field]) -> Any:
    """Turn a CLI string or a TOML value into the type of field `table[name]`, or raise
    ConfigError."""
    f = table[name]
    flag = "--" + name.replace("_", "-")
    is_list = isinstance(f.default, tuple)
    typ = _scalar_type(f)
    if is_list:
        items = [s.strip() for s in raw.split(",")] if isinstance(raw, str) else raw
        if isinstance(items, numbers.Real) and not isinstance(items, bool):
            items = [items]  # `nodes = 60` in a config file, `nodes=60` in the API: one value
        if not isinstance(items, (list, tuple)) or any(i == "" for i in items):
            raise ConfigError(f"{flag}: expected a comma-separated list, got {raw!r}")
        return tuple(_one(flag, typ, i) for i in items)
    return _one(flag, typ, raw)


def _one(flag: str, typ: type, raw: Any) -> Any:
    if typ is bool:  # a switch: the bare flag, or true/false in a config file
        if isinstance(raw, bool):
            return raw
        raise ConfigError(f"{flag}: expected true or false, got {raw!r}")
    if isinstance(raw, bool):
        raise ConfigError(f"{flag}: expected {typ.__name__}, got {raw!r}")
    try:
        if typ is int:
            if isinstance(raw, float):
                if not raw.is_integer():
                    raise ValueError
                return int(raw)
            return int(raw)
        if typ is float:
            v = float(raw)
            return v
        if typ is str:
            if not isinstance(raw, (str, int, float)):
                raise ValueError
            return str(raw)
    except (TypeError, ValueError):
        pass
    kind = {int: "a whole number", float: "a number", str: "text"}[typ]
    raise ConfigError(f"{flag}: expected {kind}, got {raw!r}")
