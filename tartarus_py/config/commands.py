"""Parameters of the commands that read, watch or study runs (`tartarus replay`, `watch`,
`study`), defined as every other parameter is (config/fields.py `param`): the flag, its
default, its range and its help come from one field. A command's positional argument (the
folder, the protocol) stays its parser's."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from tartarus_py.config.fields import (
    SHARED,
    ConfigError,
    check_fields,
    convert,
    did_you_mean,
    param,
)

__all__ = ["ReplayConfig", "StudyConfig", "WatchConfig", "from_values"]


@dataclass(frozen=True)
class ReplayConfig:
    """`tartarus replay DIR`: which traced run, drawn how."""

    run: int | None = param(
        None,
        "the run: its line in runs.jsonl, counted from 0 (omit to list the traced runs)",
        typ=int,
        lo=0,
        hi=10**9,
    )
    out: str = param(
        "",
        "FILE.mp4, FILE.gif or FILE.html (default: DIR/replay-K.mp4 with ffmpeg, .gif without)",
    )
    robot: int = param(0, "learning run: the robot shown", lo=0, hi=100_000)
    frames: int = param(200, "frames in the animation", lo=2, hi=100_000)
    fps: int = param(12, "frames per second of an MP4 or GIF", lo=1, hi=240)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class WatchConfig:
    """`tartarus watch`: which run, served where (the zenoh settings are ZenohSettings)."""

    run: str = param("", "follow only this run id (default: the latest)")
    http_host: str = param("127.0.0.1", "where the page is served")
    http_port: int = param(8750, "its port (0: a free one, printed)", lo=0, hi=65535)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class StudyConfig:
    """`tartarus study [PROTOCOL]`: which protocol, on which seeds, into which folder."""

    preset: str = param("", "a protocol shipped with tartarus-py: paper")
    out: str = param("", "results folder (default: a new one)")
    jobs: int = param(0, "worker processes (0: one per core)", lo=0, hi=4096)
    executor: str = SHARED["executor"]()
    runs: int = param(
        0,
        "a quick look: this many runs per condition on the first confirmation seed, without "
        "the sensitivity grid (the full study then runs nothing twice)",
        lo=0,
        hi=1_000_000,
    )
    seeds: str = param(
        "confirmation",
        "the protocol's 'confirmation' seeds, its 'development' seeds, or seeds of your own, "
        "comma-separated (4242,777); every result is exploratory unless they are the "
        "protocol's confirmation seeds",
    )
    claims: str = param(
        "",
        "only these claims, comma-separated (and the conditions they read); their results "
        "are exploratory, since the protocol's correction is over all its claims",
    )
    plan_runs: bool = param(
        False,
        "run the protocol on its development seeds and work out, for each confirmatory claim, "
        "the runs per confirmation seed that reach the protocol's power target after "
        "correction (writes power.csv; docs/study.md, 'Power')",
    )
    quiet: bool = param(False, "no progress bar")

    def __post_init__(self) -> None:
        check_fields(self)


def from_values(cls: type, values: dict[str, Any]) -> Any:
    """A validated `cls` from {name: raw value} (flags given, or a config file's keys)."""
    table = {f.name: f for f in dataclasses.fields(cls)}
    kw = {}
    for key, raw in values.items():
        name = key.replace("-", "_")
        if name not in table:
            raise ConfigError(f"unknown parameter {key!r}{did_you_mean(key, table)}")
        kw[name] = convert(name, raw, table)
    return cls(**kw)
