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
    "LEARN_CONFIG_FIELDS",
    "LEARN_FIELDS",
    "LearnConfig",
    "LearnParams",
    "learn_from_mapping",
    "learn_to_toml_mapping",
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
    typ: type | None = None,
) -> Any:
    meta = {
        "help": help,
        "lo": lo,
        "hi": hi,
        "lo_open": lo_open,
        "choices": choices,
        "secret": secret,
        "type": typ,  # for a default of None ("the scenario's value")
    }
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


SCHEMES = ("bcast", "ipkt")
POLICIES = ("conscientious", "least-recent", "random", "fitness-triggered")


# Parameters that emulation runs and learning runs both have: one definition each.
_SHARED: dict[str, Any] = {
    "rewire_every": lambda: _p(
        5.0, "iterations between topology rewirings (R)", lo=0, lo_open=True
    ),
    "rewire": lambda: _p(
        "global",
        "'global': a fresh random graph every R iterations; 'per-node': "
        "every R iterations each node rewires with probability --rewire-fraction",
        choices=("global", "per-node"),
    ),
    "rewire_fraction": lambda: _p(
        0.2, "share of nodes rewired per epoch with --rewire per-node", lo=0, hi=1
    ),
    "max_degree": lambda: _p(
        5, "maximum node degree; degree targets are uniform on 0..max", lo=0, hi=10_000
    ),
    "counting": lambda: _p(
        "unicast",
        "'unicast': a broadcast to k neighbours is k sends; 'radio': "
        "it is 1 send (receives are k either way)",
        choices=("unicast", "radio"),
    ),
    "policy": lambda: _p("conscientious", "iPkt migration policy", choices=POLICIES),
    "latency": lambda: _p(0.01, "message latency, in iterations", lo=0),
    "jitter": lambda: _p(
        0.1, "an iteration lasts 1 +/- jitter (uniform, drawn per iteration)", lo=0, hi=0.99
    ),
    "hello_timeout": lambda: _p(
        0.1, "how long an iPkt host waits for hello replies, in iterations", lo=0, lo_open=True
    ),
    "distance_m": lambda: _p(
        10.0, "radio distance d of the first-order energy model, metres", lo=0
    ),
    "e_elec": lambda: _p(50e-9, "radio electronics energy, J/bit", lo=0),
    "e_amp": lambda: _p(100e-12, "radio amplifier energy, J/bit/m^2", lo=0),
    "p_reeval": lambda: _p(
        0.2, "probability that an evaluation re-evaluates the champion", lo=0, hi=1
    ),
    "reeval": lambda: _p(
        "replace",
        "re-evaluated fitness replaces the old one ('replace') or is "
        "blended 0.8*old + 0.2*new ('blend')",
        choices=("replace", "blend"),
    ),
    "sigma0": lambda: _p(1.0, "initial ES mutation step", lo=0, lo_open=True),
    "sigma_min": lambda: _p(0.01, "ES step after a successful challenger", lo=0, lo_open=True),
    "sigma_max": lambda: _p(4.0, "largest ES step", lo=0, lo_open=True),
    "weight_bound": lambda: _p(4.0, "genes are clipped to [-bound, bound]", lo=0, lo_open=True),
    "init_range": lambda: _p(1.0, "initial weights uniform on [-range, range]", lo=0),
    "dwell": lambda: _p(1, "host iterations an iPkt stays before it moves", lo=1, hi=1_000_000),
}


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
    rewire_every: float = _SHARED["rewire_every"]()
    rewire: str = _SHARED["rewire"]()
    rewire_fraction: float = _SHARED["rewire_fraction"]()
    max_degree: int = _SHARED["max_degree"]()
    counting: str = _SHARED["counting"]()
    policy: str = _SHARED["policy"]()
    tolerance: float = _p(
        0.1, "OR gate solved when every |output - target| < tolerance", lo=0, hi=1, lo_open=True
    )
    solved_share: float = _p(
        0.9, "share of nodes that must hold a solution for t90", lo=0, hi=1, lo_open=True
    )
    latency: float = _SHARED["latency"]()
    jitter: float = _SHARED["jitter"]()
    # 0.1 iterations = 10 ms at the zenoh default period: a reply crosses two processes and
    # the router, and a narrow window loses replies there (docs/interpretations.md).
    hello_timeout: float = _SHARED["hello_timeout"]()
    distance_m: float = _SHARED["distance_m"]()
    e_elec: float = _SHARED["e_elec"]()
    e_amp: float = _SHARED["e_amp"]()
    p_reeval: float = _SHARED["p_reeval"]()
    reeval: str = _SHARED["reeval"]()
    p_social: float = _p(
        0.3, "bcast: probability of a social step (challenger from the inbox)", lo=0, hi=1
    )
    share_threshold: float = _p(
        0.3, "bcast: send the champion when fitness/max exceeds this", lo=0, hi=1
    )
    inbox_size: int = _p(20, "bcast: controllers kept in the inbox", lo=1, hi=100_000)
    sigma0: float = _SHARED["sigma0"]()
    sigma_min: float = _SHARED["sigma_min"]()
    sigma_max: float = _SHARED["sigma_max"]()
    weight_bound: float = _SHARED["weight_bound"]()
    init_range: float = _SHARED["init_range"]()
    dwell: int = _SHARED["dwell"]()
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


SCENARIO_NAMES = ("s1", "s2", "s3")
SHARINGS = ("none", "bcast", "ipkt")


@dataclass(frozen=True)
class LearnParams:
    """Parameters of one learning run (DESIGN.md §8, §9); every runs.jsonl row carries them.

    None means the scenario's value from the paper (ε 0.45/0.40/0.25; 200 iterations in S1,
    500 in S2/S3 for the immune learner, 400 for the single controller); rows hold the value
    used.
    """

    scenario: str = _p("s1", "task: s1, s2 or s3 (DESIGN.md §9)", choices=SCENARIO_NAMES)
    controller: str = _p(
        "immune",
        "'immune': Algorithm 1's antibody repertoire; 'single': one monolithic controller; "
        "'both': each run with each, paired by seed",
        choices=("immune", "single", "both"),
    )
    epsilon: float | None = _p(
        None,
        "cross-reactivity threshold ε (default: the scenario's, 0.45/0.40/0.25)",
        lo=0,
        lo_open=True,
        hi=2,
        typ=float,
    )
    iterations: int | None = _p(
        None,
        "training iterations (default: 200 in S1, 500 in S2/S3, 400 for --controller single "
        "in S2/S3)",
        lo=1,
        hi=10_000_000,
        typ=int,
    )
    light: str = _p(
        "",
        "light schedule: on, off, fixed (S3's: off 1-176, on to 325, off after) or random "
        "(asynchronous, each condition at least 5 iterations); default: fixed in S3, else on",
        choices=("", "on", "off", "fixed", "random"),
    )
    tau: int = _p(100, "scored control steps of one evaluation (τ)", lo=1, hi=1_000_000)
    recovery: int = _p(10, "unscored control steps before each evaluation", lo=0, hi=1_000_000)
    min_steps: int = _p(
        10,
        "an evaluation cut short before this many scored steps is scored over all its "
        "steps, recovery included",
        lo=1,
        hi=1_000_000,
    )
    c_min: float = _p(0.01, "concentration of a new antibody (C_min)", lo=0, lo_open=True)
    stimulation: float = _p(0.1, "stimulation gain k of a candidate antibody", lo=0)
    stimulation_mode: str = _p(
        "closeness",
        "'closeness': C += k(1 - ψ/ε); 'proportional': C += kψ/ε (the paper's literal wording)",
        choices=("closeness", "proportional"),
    )
    p_sharing: float = _p(
        0.7, "probability of choosing from the own candidates rather than XRep", lo=0, hi=1
    )
    decay: float = _p(0.0, "stimulation lost by every antibody per iteration", lo=0)
    share_concentration: float = _p(
        0.3,
        "share antibodies whose C exceeds this share of the scenario's maximum fitness",
        lo=0,
    )
    xrep_size: int = _p(50, "foreign antibodies kept in XRep", lo=1, hi=1_000_000)
    test_steps: int = _p(
        1500, "control steps of one testing episode (per light condition in S3)", lo=1
    )
    test_episodes: int = _p(
        3,
        "testing episodes, each from a fresh placement; measures are their means",
        lo=1,
        hi=10_000,
    )
    start: str = _p(
        "",
        "robots' start pose 'x,y,heading' (metres, degrees; default: random per run)",
    )
    robots: int = _p(1, "robots, each in its own arena, sharing by --sharing", lo=1, hi=100_000)
    sharing: str = _p("none", "how robots share antibodies: none, bcast or ipkt", choices=SHARINGS)
    ipkts: int = _p(1, "--sharing ipkt: iPkts in the swarm", lo=1, hi=100_000)
    rewire_every: float = _SHARED["rewire_every"]()
    rewire: str = _SHARED["rewire"]()
    rewire_fraction: float = _SHARED["rewire_fraction"]()
    max_degree: int = _SHARED["max_degree"]()
    counting: str = _SHARED["counting"]()
    policy: str = _SHARED["policy"]()
    latency: float = _SHARED["latency"]()
    jitter: float = _SHARED["jitter"]()
    hello_timeout: float = _SHARED["hello_timeout"]()
    distance_m: float = _SHARED["distance_m"]()
    e_elec: float = _SHARED["e_elec"]()
    e_amp: float = _SHARED["e_amp"]()
    p_reeval: float = _SHARED["p_reeval"]()
    reeval: str = _SHARED["reeval"]()
    sigma0: float = _SHARED["sigma0"]()
    sigma_min: float = _SHARED["sigma_min"]()
    sigma_max: float = _SHARED["sigma_max"]()
    weight_bound: float = _SHARED["weight_bound"]()
    init_range: float = _SHARED["init_range"]()
    dwell: int = _SHARED["dwell"]()

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.sigma_min > self.sigma_max:
            raise ConfigError(f"sigma-min ({self.sigma_min}) exceeds sigma-max ({self.sigma_max})")
        if self.sharing == "ipkt" and self.ipkts > self.robots:
            raise ConfigError(
                f"--ipkts: {self.ipkts} iPkts for {self.robots} robots (at most one per robot)"
            )
        self.start_pose()  # raises on a malformed --start

    def start_pose(self) -> tuple[float, float, float] | None:
        """--start as (x, y, heading in radians), or None for a random start."""
        if not self.start:
            return None
        try:
            parts = [float(v) for v in self.start.split(",")]
        except ValueError:
            parts = []
        if len(parts) not in (2, 3) or not all(map(math.isfinite, parts)):
            raise ConfigError(f"--start: expected 'x,y' or 'x,y,heading', got {self.start!r}")
        heading = math.radians(parts[2]) if len(parts) == 3 else 0.0
        return parts[0], parts[1], heading


@dataclass(frozen=True)
class LearnConfig:
    """Which runs `tartarus learn` makes, and where their results go."""

    runs: int = _p(10, "independent runs (the paper made 10 per scenario)", lo=1, hi=1_000_000)
    seed: int = _p(
        0, "seed; run r uses the same derived seed for both controllers", lo=0, hi=2**63 - 1
    )
    jobs: int = _p(0, "parallel worker processes (0: one per core)", lo=0, hi=4096)
    out: str = _p("", "results folder (default: a new timestamped folder under results/)")
    backend: str = _p(
        "sim",
        "'sim': robots as nodes of the embedded backend; 'zenoh': one process per robot "
        "sharing over a zenoh router on loopback",
        choices=("sim", "zenoh"),
    )
    body: str = _p(
        "sim",
        "'sim': the arena inside the learner; 'emulated-nxt': each robot drives its own "
        "emulated NXT brick through nxt-python (needs --backend zenoh)",
        choices=("sim", "emulated-nxt"),
    )
    period: float = _p(
        0.1, "--backend zenoh: control period of a robot process, seconds", lo=0, hi=60
    )
    time_scale: float = _p(
        1.0,
        "--body emulated-nxt: arena seconds per wall-clock second in the emulated bricks",
        lo=0,
        lo_open=True,
        hi=1000,
    )
    params: LearnParams = field(default_factory=LearnParams, metadata={"help": ""})

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.body == "emulated-nxt" and self.backend != "zenoh":
            raise ConfigError("--body emulated-nxt needs --backend zenoh (a process per robot)")


RUN_FIELDS = tuple(f for f in dataclasses.fields(RunParams))
ZENOH_FIELDS = tuple(f for f in dataclasses.fields(ZenohSettings))
SWEEP_FIELDS = tuple(
    f for f in dataclasses.fields(SweepConfig) if f.name not in ("params", "zenoh")
)
LEARN_FIELDS = tuple(dataclasses.fields(LearnParams))
LEARN_CONFIG_FIELDS = tuple(f for f in dataclasses.fields(LearnConfig) if f.name != "params")
LEARN_TABLE = {f.name: f for f in LEARN_FIELDS + LEARN_CONFIG_FIELDS}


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
    if v is None and m.get("type") is not None:
        return  # "use the scenario's default"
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
    if f.metadata.get("type") is not None:
        return f.metadata["type"]
    default = f.default
    if isinstance(default, tuple):
        default = default[0]
    return type(default)


def convert(name: str, raw: Any, table: dict[str, dataclasses.Field] | None = None) -> Any:
    """Turn a CLI string or a TOML value into the field's type, or raise ConfigError."""
    f = (_ALL if table is None else table)[name]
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


def learn_from_mapping(values: dict[str, Any]) -> LearnConfig:
    """A validated LearnConfig from {name: raw value}; unknown names are errors."""
    run_kw, cfg_kw = {}, {}
    run_names = {f.name for f in LEARN_FIELDS}
    for key, raw in values.items():
        name = key.replace("-", "_")
        if name not in LEARN_TABLE:
            raise ConfigError(f"unknown parameter {key!r}")
        (run_kw if name in run_names else cfg_kw)[name] = convert(name, raw, LEARN_TABLE)
    return LearnConfig(**cfg_kw, params=LearnParams(**run_kw))


def learn_to_toml_mapping(cfg: LearnConfig) -> dict[str, Any]:
    """The resolved learning config as flat {flag-name: value} (None values left out)."""
    out: dict[str, Any] = {}
    for f in LEARN_CONFIG_FIELDS:
        out[f.name.replace("_", "-")] = getattr(cfg, f.name)
    for f in LEARN_FIELDS:
        v = getattr(cfg.params, f.name)
        if v is not None:
            out[f.name.replace("_", "-")] = v
    return out


def zenoh_from_mapping(values: dict[str, Any]) -> ZenohSettings:
    """ZenohSettings from {name: raw value}, ignoring names that are not zenoh settings."""
    names = {f.name for f in ZENOH_FIELDS}
    kw = {k.replace("-", "_"): v for k, v in values.items()}
    return ZenohSettings(**{k: convert(k, v) for k, v in kw.items() if k in names})


def load_toml(path: str | Path, known: set[str] | None = None) -> dict[str, Any]:
    """Read a config file into {name: value}; malformed TOML, nested tables or keys not in
    `known` (default: the emulator's parameters) are ConfigErrors."""
    known = set(_ALL) if known is None else known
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
        if key.replace("-", "_") not in known:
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
