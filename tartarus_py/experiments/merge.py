"""`tartarus merge A B --out C`: the runs of emulation results folders made under the same
parameters, in one new folder, as if one sweep had made them (docs/results.md, "Merging").

Folders may differ only where a resumed sweep may (sizes, schemes, iPkt counts, runs, the
variant axes, jobs, backend settings); anything else that changes a run's outcome (the seed,
the backend, a run parameter) is refused in one line naming the keys. C's config.toml is the
union of theirs, so `tartarus emulate --config C/config.toml --out C` runs the combinations
none of them made. A run in several folders is one run (the same seed and parameters): the
first folder's row is kept. Traces named by the kept rows are copied into C's traces/.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tartarus_py.config import (
    ENVIRONMENT,
    ConfigError,
    SweepConfig,
    load_toml,
    sweep_from_mapping,
    to_toml_mapping,
)
from tartarus_py.experiments.orgate.runs import SHAPE_ONLY, plan, row_key
from tartarus_py.experiments.sweep import locked, open_results
from tartarus_py.results.store import REQUIRED, atomic, inside, one_per_run, read_runs

__all__ = ["Merged", "merge"]

# config.toml keys of several values, merged as their union (in the order first seen)
_LISTS = ("nodes", "schemes", "ipkts", "counting", "policy", "task", "learner")


@dataclass(frozen=True)
class Merged:
    """What a merge did: the rows kept and, per source, (folder, runs read, runs taken, runs
    already taken from an earlier folder, runs outside its own config.toml: an older shape)."""

    rows: list[dict[str, Any]]
    sources: list[tuple[Path, int, int, int, int]]
    traces_missing: int


def _config(folder: Path) -> dict[str, Any]:
    if not (folder / "runs.jsonl").is_file() or not (folder / "config.toml").is_file():
        raise ConfigError(
            f"{str(folder)!r} is not a results folder (it lacks runs.jsonl or config.toml)"
        )
    if (folder / "events.jsonl").exists():
        raise ConfigError(
            f"{str(folder)!r} is a `tartarus learn` folder; merge takes `tartarus emulate` folders"
        )
    raw = load_toml(folder / "config.toml")
    return {k.replace("_", "-"): v for k, v in raw.items()}


def _union(values: list[Any]) -> Any:
    items: list[Any] = []
    for v in values:
        for item in v if isinstance(v, list) else [v]:
            if item not in items:
                items.append(item)
    return items[0] if len(items) == 1 and not isinstance(values[0], list) else items


def merged_config(configs: list[tuple[Path, dict[str, Any]]]) -> dict[str, Any]:
    """The flat config of the merged folder, or a ConfigError naming the keys folders differ in."""
    # A folder written before a parameter existed holds its default (sweep.open_results).
    usual = to_toml_mapping(SweepConfig())
    configs = [(f, {**{k: v for k, v in usual.items() if k not in c}, **c}) for f, c in configs]
    (first, base), rest = configs[0], configs[1:]
    for folder, cfg in rest:
        mine = {k: v for k, v in base.items() if k not in SHAPE_ONLY}
        theirs = {k: v for k, v in cfg.items() if k not in SHAPE_ONLY}
        diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        if diff:
            raise ConfigError(
                f"{str(first)!r} and {str(folder)!r} are not one sweep's parameters "
                f"(differ in: {', '.join(diff)}); merge takes folders that differ only in "
                f"{', '.join(_LISTS)} and runs"
            )
    out = dict(base)
    for key in _LISTS:
        present = [cfg[key] for _, cfg in configs if key in cfg]
        if present:
            out[key] = _union(present)
    if "nodes" in out:
        out["nodes"] = sorted(out["nodes"]) if isinstance(out["nodes"], list) else out["nodes"]
    out["runs"] = max(cfg.get("runs", 10) for _, cfg in configs)
    out["trace"] = any(cfg.get("trace", False) for _, cfg in configs)
    return out


def merge(sources: list[Path], out: Path) -> Merged:
    """Merge the results folders `sources` into the new folder `out` (see the module)."""
    if len(sources) < 2:
        raise ConfigError("merge: name at least two results folders")
    if len({src.resolve() for src in sources}) < len(sources):
        raise ConfigError("merge: a folder is named twice")
    for src in sources:
        if src.resolve() == out.resolve():
            raise ConfigError(f"--out {str(out)!r} is one of the folders merged; name a new one")
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"--out {str(out)!r} is not empty; name a new folder")
    configs = [(src, _config(src)) for src in sources]
    mapping = merged_config(configs)
    mapping["out"] = str(out)
    cfg = sweep_from_mapping({k: v for k, v in mapping.items() if k != ENVIRONMENT})
    wanted = {s.key: i for i, s in enumerate(plan(cfg))}
    kept: dict[tuple, tuple[dict[str, Any], Path]] = {}
    counts = []
    for src, cfg_of in configs:
        read = read_runs(inside(src / "runs.jsonl"), REQUIRED)
        keyed = [r for r in read if _keyed(r)]
        rows = one_per_run(keyed, row_key)
        own = {s.key for s in plan(sweep_from_mapping(dict(cfg_of)))}
        taken = twice = 0
        unnamed = len(read) - len(keyed)  # rows naming no run (edited by hand)
        outside = unnamed
        for row in rows:
            key = row_key(row)
            if key not in own or key not in wanted:
                outside += 1
            elif key in kept:
                twice += 1
            else:
                kept[key] = (row, src)
                taken += 1
        counts.append((src, len(rows) + unnamed, taken, twice, outside))
    ordered = sorted(kept.items(), key=lambda kv: wanted[kv[0]])
    open_results(out, mapping, SHAPE_ONLY)
    missing = 0
    with locked(out):
        rows = []
        for _, (row, src) in ordered:
            row = dict(row)
            if row.get("trace"):
                row["trace"], lost = _copy_trace(src, out, row["trace"])
                missing += lost
            rows.append(row)
        with atomic(out / "runs.jsonl") as tmp:
            tmp.write_text("".join(_line(r) for r in rows))
    return Merged(rows, counts, missing)


def _keyed(row: dict[str, Any]) -> bool:
    """Whether a row names a run at all (its key's values are plain, hashable values)."""
    try:
        hash(row_key(row))
    except TypeError:
        return False
    return True


def _copy_trace(src: Path, out: Path, name: Any) -> tuple[str | None, int]:
    """Copy a row's trace file (a plain file inside `src`, never through a link) into
    `out`/traces; (its name in `out`, 0), or (None, 1) when it is not there to copy."""
    path = src / str(name)
    try:
        traces = src / "traces"
        if traces.is_symlink() or path.is_symlink() or path.resolve().parent != traces.resolve():
            return None, 1
        if not path.is_file():
            return None, 1
        dest = inside(out / "traces")
        dest.mkdir(exist_ok=True)
        shutil.copyfile(path, inside(dest / path.name))
    except OSError:
        return None, 1
    return f"traces/{path.name}", 0


def _line(row: dict[str, Any]) -> str:
    return json.dumps(row, separators=(",", ":")) + "\n"
