"""Config files and mappings: TOML in, validated configs out, resolved configs back to TOML.

A config file's keys are the flag names (`rewire-every` or `rewire_every`); flags given on the
command line override them. `config.toml` in a results folder is the resolved config in the
same flat form, passwords left out.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

from tartarus_py.config.emulate import RunParams, SweepConfig
from tartarus_py.config.fields import ConfigError, convert, did_you_mean
from tartarus_py.config.learn import LearnConfig, LearnParams
from tartarus_py.config.zenoh import ZenohSettings

__all__ = [
    "EMULATE_TABLE",
    "ENVIRONMENT",
    "LEARN_CONFIG_FIELDS",
    "LEARN_FIELDS",
    "LEARN_TABLE",
    "RUN_FIELDS",
    "SWEEP_FIELDS",
    "ZENOH_FIELDS",
    "learn_from_mapping",
    "learn_to_toml_mapping",
    "load_toml",
    "sweep_from_mapping",
    "to_toml_mapping",
    "zenoh_from_mapping",
]


def _own_first(cls: type) -> tuple[dataclasses.Field, ...]:
    """`cls`'s fields, those it declares first and then its shared base's (config/common.py):
    a command's help and config.toml open with what is its own (`--nodes` before `--jobs`)."""
    shared = {f.name for base in cls.__mro__[1:] if dataclasses.is_dataclass(base)
              for f in dataclasses.fields(base)}  # fmt: skip
    fields = dataclasses.fields(cls)
    return tuple(f for f in fields if f.name not in shared) + tuple(
        f for f in fields if f.name in shared
    )


def _top(cls: type) -> tuple[dataclasses.Field, ...]:
    nested = ("params", "zenoh", "variants")
    return tuple(f for f in _own_first(cls) if f.name not in nested)


# config.toml's table of the machine that wrote a results folder (experiments/sweep.py's
# `environment`): not a parameter, so a config file may hold it and it is ignored.
ENVIRONMENT = "environment"

RUN_FIELDS = _own_first(RunParams)
ZENOH_FIELDS = tuple(dataclasses.fields(ZenohSettings))
SWEEP_FIELDS = _top(SweepConfig)
LEARN_FIELDS = _own_first(LearnParams)
LEARN_CONFIG_FIELDS = _top(LearnConfig)
EMULATE_TABLE = {f.name: f for f in RUN_FIELDS + SWEEP_FIELDS + ZENOH_FIELDS}
LEARN_TABLE = {f.name: f for f in LEARN_FIELDS + LEARN_CONFIG_FIELDS + ZENOH_FIELDS}


def _from_mapping(cls: type, params_cls: type, values: dict[str, Any]) -> Any:
    table = {f.name: f for f in dataclasses.fields(params_cls) + _top(cls) + ZENOH_FIELDS}
    params = {f.name for f in dataclasses.fields(params_cls)}
    zenoh = {f.name for f in ZENOH_FIELDS}
    swept = "variants" in {f.name for f in dataclasses.fields(cls)}
    p_kw, z_kw, kw, variants = {}, {}, {}, {}
    for key, raw in values.items():
        name = key.replace("-", "_")
        if name not in table:
            raise ConfigError(f"unknown parameter {key!r}{did_you_mean(key, table)}")
        if swept and table[name].metadata.get("axis"):
            many = _axis_values(name, raw, table)
            p_kw[name] = many[0]
            if len(many) > 1:
                variants[name] = many
            continue
        target = p_kw if name in params else z_kw if name in zenoh else kw
        target[name] = convert(name, raw, table)
    if swept:
        order = [f.name for f in dataclasses.fields(params_cls) if f.name in variants]
        kw["variants"] = tuple((name, variants[name]) for name in order)
    return cls(**kw, params=params_cls(**p_kw), zenoh=ZenohSettings(**z_kw))


def _axis_values(name: str, raw: Any, table: dict[str, dataclasses.Field]) -> tuple[Any, ...]:
    """A sweep axis' values (`--policy a,b`, `policy = ["a", "b"]` or one value), each
    converted as the one-value parameter is; repeats are dropped."""
    items = [s.strip() for s in raw.split(",")] if isinstance(raw, str) else raw
    if not isinstance(items, (list, tuple)):
        items = [items]
    if not items or any(i == "" for i in items):
        flag = "--" + name.replace("_", "-")
        raise ConfigError(f"{flag}: expected a value or a comma-separated list, got {raw!r}")
    return tuple(dict.fromkeys(convert(name, i, table) for i in items))


def sweep_from_mapping(values: dict[str, Any]) -> SweepConfig:
    """A validated SweepConfig from {field name: raw value}; unknown names are errors."""
    return _from_mapping(SweepConfig, RunParams, values)


def learn_from_mapping(values: dict[str, Any]) -> LearnConfig:
    """A validated LearnConfig from {name: raw value}; unknown names are errors."""
    return _from_mapping(LearnConfig, LearnParams, values)


def zenoh_from_mapping(values: dict[str, Any]) -> ZenohSettings:
    """ZenohSettings from {name: raw value}, ignoring names that are not zenoh settings."""
    table = {f.name: f for f in ZENOH_FIELDS}
    kw = {k.replace("-", "_"): v for k, v in values.items()}
    return ZenohSettings(**{k: convert(k, v, table) for k, v in kw.items() if k in table})


def _to_mapping(cfg: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    parts = [(cfg, _top(type(cfg))), (cfg.params, _own_first(type(cfg.params)))]
    parts.append((cfg.zenoh, [f for f in ZENOH_FIELDS if not f.metadata["secret"]]))
    swept = dict(cfg.variants) if isinstance(cfg, SweepConfig) else {}  # axes' lists
    for obj, fields in parts:
        for f in fields:
            v = getattr(obj, f.name)
            if obj is cfg.params and f.name in swept:
                v = swept[f.name]
            if v is not None:  # None: "the scenario's value", resolved in each row
                out[f.name.replace("_", "-")] = list(v) if isinstance(v, tuple) else v
    return out


def to_toml_mapping(cfg: SweepConfig) -> dict[str, Any]:
    """The resolved config as flat {flag-name: value}, the form config.toml is written in."""
    return _to_mapping(cfg)


def learn_to_toml_mapping(cfg: LearnConfig) -> dict[str, Any]:
    """The resolved learning config as flat {flag-name: value} (None values left out)."""
    return _to_mapping(cfg)


def load_toml(path: str | Path, known: set[str] | None = None) -> dict[str, Any]:
    """Read a config file into {name: value}; malformed TOML, nested tables or keys not in
    `known` (default: the emulator's parameters) are ConfigErrors."""
    known = set(EMULATE_TABLE) if known is None else known
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {str(path)!r}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"config file {str(path)!r} nests too deep to read") from None
    if isinstance(data.get(ENVIRONMENT), dict):
        del data[ENVIRONMENT]
    for key, value in data.items():
        if isinstance(value, dict):
            raise ConfigError(f"config file {str(path)!r}: unknown table [{key}]")
        if key.replace("-", "_") not in known:
            hint = did_you_mean(key, known)
            raise ConfigError(f"config file {str(path)!r}: unknown key {key!r}{hint}")
    return data
