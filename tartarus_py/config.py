"""Every parameter of an emulation, defined once: name, default, meaning, valid range.

The CLI flag (``--rewire-every``), the TOML key (``rewire-every`` or ``rewire_every``) and the
results field (``rewire_every``) are the same name. ``RunParams`` holds what one run depends on;
``SweepConfig`` adds what chooses the set of runs (sizes, schemes, iPkt counts, repetitions).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "ZENOH_FIELDS",
    "RunSpec",
    "ConfigError",
    "ZenohSettings",
    "RunParams",
    "SweepConfig",
    "load_toml",
    "parse_ipkts",
    "resolve_ipkts",
    "sweep_from_mapping",
    "to_toml_mapping",
    "zenoh_from_mapping",
]


class ConfigError(ValueError):
    """A parameter value or config file the user gave is not valid (one-line message)."""


def _p(
    default: Any,
    help: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | None = None,
    secret: bool = False,
) -> Any:
    meta = {
        "help": help,
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "choices": choices,
        "secret": secret,
    }
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


SCHEMES = ("bcast", "ipkt")
POLICIES = ("conscientious", "least-recent", "random", "fitness-triggered")


@dataclass(frozen=True)
class RunParams:
    """Parameters of one emulation run (DESIGN.md §4–§7); every runs.jsonl row carries them."""

    iterations: int = _p(2000, "iteration cap per node", lo=1, hi=10_000_000)
    until: str = _p(
        "converged",
        "end a run when 90%% of nodes hold a solution ('converged') "
        "or only at the iteration cap ('cap')",
        choices=("converged", "cap"),
    )
    rewire_every: float = _p(5.0, "iterations between topology rewirings (R)", lo=0, lo_open=True)
    rewire: str = _p(
        "global",
        "'global': a fresh random graph every R iterations; 'per-node': "
        "every R iterations each node rewires with probability --rewire-fraction",
        choices=("global", "per-node"),
    )
    rewire_fraction: float = _p(
        0.2, "share of nodes rewired per epoch with --rewire per-node", lo=0, hi=1
    )
    max_degree: int = _p(
        5, "maximum node degree; degree targets are uniform on 0..max", lo=0, hi=10_000
    )
    counting: str = _p(
        "unicast",
        "'unicast': a broadcast to k neighbours is k sends; 'radio': "
        "it is 1 send (receives are k either way)",
        choices=("unicast", "radio"),
    )
    policy: str = _p("conscientious", "iPkt migration policy", choices=POLICIES)
    tolerance: float = _p(
        0.1, "OR gate solved when every |output - target| < tolerance", lo=0, hi=1, lo_open=True
    )
    solved_share: float = _p(
        0.9, "share of nodes that must hold a solution for t90", lo=0, hi=1, lo_open=True
    )
    latency: float = _p(0.01, "message latency, in iterations", lo=0)
    jitter: float = _p(
        0.1, "an iteration lasts 1 +/- jitter (uniform, drawn per iteration)", lo=0, hi=0.99
    )
    # 0.1 iterations = 10 ms at the zenoh default period: a reply crosses two processes and
    # the router, and a narrow window loses replies there (docs/interpretations.md).
    hello_timeout: float = _p(
        0.1, "how long an iPkt host waits for hello replies, in iterations", lo=0, lo_open=True
    )
    distance_m: float = _p(10.0, "radio distance d of the first-order energy model, metres", lo=0)
    e_elec: float = _p(50e-9, "radio electronics energy, J/bit", lo=0)
    e_amp: float = _p(100e-12, "radio amplifier energy, J/bit/m^2", lo=0)
    p_reeval: float = _p(
        0.2, "probability that an evaluation re-evaluates the champion", lo=0, hi=1
    )
    reeval: str = _p(
        "replace",
        "re-evaluated fitness replaces the old one ('replace') or is "
        "blended 0.8*old + 0.2*new ('blend')",
        choices=("replace", "blend"),
    )
    p_social: float = _p(
        0.3, "bcast: probability of a social step (challenger from the inbox)", lo=0, hi=1
    )
    share_threshold: float = _p(
        0.3, "bcast: send the champion when fitness/max exceeds this", lo=0, hi=1
    )
    inbox_size: int = _p(20, "bcast: controllers kept in the inbox", lo=1, hi=100_000)
    sigma0: float = _p(1.0, "initial ES mutation step", lo=0, lo_open=True)
    sigma_min: float = _p(0.01, "ES step after a successful challenger", lo=0, lo_open=True)
    sigma_max: float = _p(4.0, "largest ES step", lo=0, lo_open=True)
    weight_bound: float = _p(4.0, "genes are clipped to [-bound, bound]", lo=0, lo_open=True)
    init_range: float = _p(1.0, "initial weights uniform on [-range, range]", lo=0)
    dwell: int = _p(1, "host iterations an iPkt stays before it moves", lo=1, hi=1_000_000)
    trigger_fitness: float = _p(
        0.9, "fitness-triggered policy: move once the carried fitness/max reaches this", lo=0, hi=1
    )
    max_dwell: int = _p(
        10,
        "fitness-triggered policy: move anyway after this many host iterations",
        lo=1,
        hi=1_000_000,
    )
    # 0.1 s is the paper's 10 Hz control loop; at 0.05 s delivery through two processes and the
    # router is a tenth of an iteration and slows broadcast spreading measurably (docs).
    period: float = _p(0.1, "zenoh backend: wall-clock seconds per iteration", lo=0.001, hi=60)

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.sigma_min > self.sigma_max:
            raise ConfigError(f"sigma-min ({self.sigma_min}) exceeds sigma-max ({self.sigma_max})")


@dataclass(frozen=True)
class ZenohSettings:
    """How zenoh sessions are opened (DESIGN.md §3): the router, the credentials, TLS, ACL.

    Passwords are never written into results files.
    """

    connect: str = _p(
        "",
        "join this zenoh router endpoint (e.g. tcp/192.168.1.5:7447) instead "
        "of starting one on loopback",
    )
    listen: str = _p("tcp/127.0.0.1:0", "where a router started here listens (port 0: a free port)")
    swarm_key_file: str = _p(
        "",
        "file with the swarm key (hex, at least 32 digits); default: "
        "$TARTARUS_SWARM_KEY, else a fresh key per run",
    )
    user: str = _p("", "zenoh user of this process (the launcher is the controller)")
    password: str = _p("", "password of --user", secret=True)
    node_user: str = _p(
        "", "zenoh user of the node processes the launcher starts (default: --user)"
    )
    node_password: str = _p("", "password of --node-user (default: --password)", secret=True)
    users_file: str = _p("", "router: a file of user:password lines; turns authentication on")
    tls_root_ca: str = _p("", "TLS: certificate authority that signs the router's certificate")
    tls_cert: str = _p("", "TLS: the router's certificate (PEM)")
    tls_key: str = _p("", "TLS: the router's private key (PEM)")
    acl: str = _p(
        "off",
        "router: 'on' lets only --user (the controller) publish topology and control keys",
        choices=("off", "on"),
    )
    launch_timeout: float = _p(
        30.0,
        "zenoh backend: seconds to wait for every node to be alive",
        lo=0,
        lo_open=True,
        hi=3600,
    )

    def __post_init__(self) -> None:
        _check_fields(self)


@dataclass(frozen=True)
class SweepConfig:
    """Which runs `tartarus emulate` makes, and where their results go."""

    nodes: tuple[int, ...] = _p(
        (20, 40, 80), "network sizes N, comma-separated", lo=1, hi=1_000_000
    )
    schemes: tuple[str, ...] = _p(SCHEMES, "sharing schemes, comma-separated", choices=SCHEMES)
    ipkts: tuple[str, ...] = _p(
        ("5%", "10%", "20%"),
        "iPkt counts for the ipkt scheme: numbers "
        "or percentages of N (at least 1), comma-separated",
    )
    runs: int = _p(10, "runs per (N, scheme, iPkts) cell", lo=1, hi=1_000_000)
    seed: int = _p(
        0,
        "sweep seed; run r of size N uses the same derived seed for every scheme",
        lo=0,
        hi=2**63 - 1,
    )
    backend: str = _p(
        "sim",
        "'sim': embedded discrete-event backend (simpy, deterministic); "
        "'zenoh': one OS process per node over Eclipse Zenoh",
        choices=("sim", "zenoh"),
    )
    jobs: int = _p(0, "parallel worker processes (0: one per core)", lo=0, hi=4096)
    out: str = _p("", "results folder (default: a new timestamped folder under results/)")
    params: RunParams = field(default_factory=RunParams, metadata={"help": ""})
    zenoh: ZenohSettings = field(default_factory=ZenohSettings, metadata={"help": ""})

    def __post_init__(self) -> None:
        _check_fields(self)
        for spec in self.ipkts:
            parse_ipkts(spec)
        if not self.nodes or not self.schemes:
            raise ConfigError("--nodes and --schemes need at least one value")
        if "ipkt" in self.schemes:
            if not self.ipkts:
                raise ConfigError("--ipkts needs at least one value with the ipkt scheme")
            for n in self.nodes:
                resolve_ipkts(self.ipkts, n)


@dataclass(frozen=True)
class RunSpec:
    """One run of the sweep. `run_seed` alone fixes every random draw of the run."""

    nodes: int
    scheme: str
    ipkts: int
    run: int
    seed: int
    run_seed: int
    params: RunParams
    backend: str = "sim"

    @property
    def key(self) -> tuple[int, str, int, int]:
        return (self.nodes, self.scheme, self.ipkts, self.run)


RUN_FIELDS = tuple(f for f in dataclasses.fields(RunParams))
ZENOH_FIELDS = tuple(f for f in dataclasses.fields(ZenohSettings))
SWEEP_FIELDS = tuple(
    f for f in dataclasses.fields(SweepConfig) if f.name not in ("params", "zenoh")
)


def _check_fields(obj: Any) -> None:
    for f in dataclasses.fields(obj):
        if f.name in ("params", "zenoh"):
            continue
        value = getattr(obj, f.name)
        for v in value if isinstance(value, tuple) else (value,):
            _check_value(f, v)


def _check_value(f: dataclasses.Field, v: Any) -> None:
    flag = "--" + f.name.replace("_", "-")
    m = f.metadata
    if isinstance(v, bool):
        raise ConfigError(f"{flag}: expected a number, got {v!r}")
    if isinstance(v, float) and not math.isfinite(v):
        raise ConfigError(f"{flag}: expected a finite number, got {v!r}")
    if m.get("choices") and v not in m["choices"]:
        raise ConfigError(f"{flag}: unknown value {v!r} (choose from {', '.join(m['choices'])})")
    lo, hi = m.get("lo"), m.get("hi")
    if lo is not None and (v < lo or (m.get("lo_open") and v == lo)):
        rel = ">" if m.get("lo_open") else ">="
        raise ConfigError(f"{flag}: {v!r} is out of range (must be {rel} {lo:g})")
    if hi is not None and v > hi:
        raise ConfigError(f"{flag}: {v!r} is out of range (must be <= {hi:g})")


def parse_ipkts(spec: str) -> tuple[str, float]:
    """'5%' -> ('pct', 5.0); '3' -> ('count', 3.0). Raises ConfigError on anything else."""
    s = str(spec).strip()
    try:
        value = float(s[:-1]) if s.endswith("%") else int(s)
    except ValueError:
        raise ConfigError(f"--ipkts: {s!r} is not a count or a percentage like 10%") from None
    if s.endswith("%"):
        if not (math.isfinite(value) and 0 < value <= 100):
            raise ConfigError(f"--ipkts: {s!r} must be a percentage in (0%, 100%]")
        return ("pct", value)
    count = value
    if count < 1:
        raise ConfigError(f"--ipkts: {s!r} must be at least 1")
    return ("count", float(count))


def resolve_ipkts(specs: tuple[str, ...], n: int) -> tuple[int, ...]:
    """The distinct iPkt counts the specs give at size N (DESIGN.md §7: x ∝ N, at least 1)."""
    counts: list[int] = []
    for spec in specs:
        kind, value = parse_ipkts(spec)
        x = max(1, round(value * n / 100)) if kind == "pct" else int(value)
        if x > n:
            raise ConfigError(
                f"--ipkts: {spec} gives {x} iPkts for {n} nodes (at most one per node)"
            )
        if x not in counts:
            counts.append(x)
    return tuple(counts)


# --- converting from CLI strings and TOML values -------------------------------------------

_ALL = {f.name: f for f in RUN_FIELDS + SWEEP_FIELDS + ZENOH_FIELDS}


def _scalar_type(f: dataclasses.Field) -> type:
    default = f.default
    if isinstance(default, tuple):
        default = default[0]
    return type(default)


def convert(name: str, raw: Any) -> Any:
    """Turn a CLI string or a TOML value into the field's type, or raise ConfigError."""
    f = _ALL[name]
    flag = "--" + name.replace("_", "-")
    is_list = isinstance(f.default, tuple)
    typ = _scalar_type(f)
    if is_list:
        items = [s.strip() for s in raw.split(",")] if isinstance(raw, str) else raw
        if not isinstance(items, (list, tuple)) or any(i == "" for i in items):
            raise ConfigError(f"{flag}: expected a comma-separated list, got {raw!r}")
        return tuple(_one(flag, typ, i) for i in items)
    return _one(flag, typ, raw)


def _one(flag: str, typ: type, raw: Any) -> Any:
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


def sweep_from_mapping(values: dict[str, Any]) -> SweepConfig:
    """Build a validated SweepConfig from {field name: raw value}; unknown names are errors."""
    run_kw, zenoh_kw, sweep_kw = {}, {}, {}
    run_names = {f.name for f in RUN_FIELDS}
    zenoh_names = {f.name for f in ZENOH_FIELDS}
    for key, raw in values.items():
        name = key.replace("-", "_")
        if name not in _ALL:
            raise ConfigError(f"unknown parameter {key!r}")
        target = run_kw if name in run_names else zenoh_kw if name in zenoh_names else sweep_kw
        target[name] = convert(name, raw)
    return SweepConfig(**sweep_kw, params=RunParams(**run_kw), zenoh=ZenohSettings(**zenoh_kw))


def zenoh_from_mapping(values: dict[str, Any]) -> ZenohSettings:
    """ZenohSettings from {name: raw value}, ignoring names that are not zenoh settings."""
    names = {f.name for f in ZENOH_FIELDS}
    kw = {k.replace("-", "_"): v for k, v in values.items()}
    return ZenohSettings(**{k: convert(k, v) for k, v in kw.items() if k in names})


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a config file into {name: value}; malformed TOML or nested tables are ConfigErrors."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {str(path)!r}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {exc}") from None
    for key, value in data.items():
        if isinstance(value, dict):
            raise ConfigError(f"config file {str(path)!r}: unknown table [{key}]")
        if key.replace("-", "_") not in _ALL:
            raise ConfigError(f"config file {str(path)!r}: unknown key {key!r}")
    return data


def to_toml_mapping(cfg: SweepConfig) -> dict[str, Any]:
    """The resolved config as flat {flag-name: value}, the form config.toml is written in."""
    out: dict[str, Any] = {}
    for f in SWEEP_FIELDS:
        v = getattr(cfg, f.name)
        out[f.name.replace("_", "-")] = list(v) if isinstance(v, tuple) else v
    for f in RUN_FIELDS:
        out[f.name.replace("_", "-")] = getattr(cfg.params, f.name)
    for f in ZENOH_FIELDS:
        if not f.metadata["secret"]:
            out[f.name.replace("_", "-")] = getattr(cfg.zenoh, f.name)
    return out
