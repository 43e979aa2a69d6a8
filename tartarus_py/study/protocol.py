"""A study's protocol (docs/study.md, "Protocol"): hypotheses, metrics, tests, α, seeds and run
counts, fixed in a TOML file before any run.

`load_protocol` reads and checks it whole: an unknown key, metric, test, condition or parameter,
or a confirmation seed that development used, is a one-line `ConfigError` before anything runs.
Conditions are validated by building the config `tartarus learn` or `tartarus emulate` would
build from the same names, so a condition means exactly what the command means.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from tartarus_py.analysis.measures import measure
from tartarus_py.config import ConfigError, learn_from_mapping, sweep_from_mapping
from tartarus_py.config.fields import did_you_mean

__all__ = ["Claim", "Condition", "Protocol", "Sensitivity", "load_protocol", "preset"]

TESTS = ("paired", "unpaired", "one-sample", "rate", "trend")
EXPERIMENTS = ("learn", "emulate")
# What the study decides for every condition, so a protocol cannot set it.
OWNED = ("runs", "seed", "jobs", "executor", "out", "backend", "nodes-list", "schemes")

_TOP = {"name", "description", "alpha", "bootstrap", "runs", "seeds", "conditions", "claims"}
_TOP |= {"sensitivity", "verdict", "power"}
_VERDICT = {"seeds_agree"}
_POWER = {"target", "max_runs", "sims"}
_SEEDS = {"development", "confirmation"}
_CONDITION = {"experiment", "params", "runs", "note"}
_CLAIM = {"id", "paper", "hypothesis", "metric", "test", "a", "b", "alternative", "status"}
_CLAIM |= {"controls", "min_rate", "mu", "conditions", "factor", "absent", "note"}
_CLAIM |= {"structural", "structural_controls", "power", "unpowered"}
_SENSITIVITY = {"param", "values", "claims", "runs"}


@dataclass(frozen=True)
class Condition:
    """A set of runs: one experiment with these parameters (flag names)."""

    name: str
    experiment: str
    params: tuple[tuple[str, Any], ...]
    runs: int

    def with_param(self, key: str, value: Any) -> Condition:
        params = dict(self.params) | {key: value}
        label = f"{self.name}[{key}={value}]"
        return dataclasses.replace(self, name=label, params=tuple(sorted(params.items())))


@dataclass(frozen=True)
class Claim:
    """A hypothesis and its test, over conditions named in the protocol."""

    id: str
    paper: str
    hypothesis: str
    metric: str
    test: str
    a: str = ""
    b: str = ""
    alternative: str = "greater"
    status: str = "confirmatory"
    controls: tuple[str, ...] = ()
    min_rate: float = 0.9
    mu: float = 0.0
    conditions: tuple[str, ...] = ()  # trend: the conditions ordered by `factor`
    factor: str = ""
    absent: float | None = None  # the value that means the behaviour never occurred
    structural: bool = False  # true by how the learner is built: reported, never evidence
    structural_controls: tuple[str, ...] = ()  # controls that cannot have it by construction
    power: float | None = None  # development estimate of its power at the protocol's runs
    unpowered: bool = False  # its development effect is absent or reversed: not sized by it

    def uses(self) -> tuple[str, ...]:
        """Every condition the claim reads."""
        names = (self.a, self.b, *self.controls, *self.conditions)
        return tuple(dict.fromkeys(n for n in names if n))


@dataclass(frozen=True)
class Sensitivity:
    """One factor varied at a time: the claims re-tested at each value."""

    param: str
    values: tuple[Any, ...]
    claims: tuple[str, ...]
    runs: int


@dataclass(frozen=True)
class Protocol:
    name: str
    description: str
    alpha: float
    bootstrap: int
    runs: int
    development: tuple[int, ...]
    confirmation: tuple[int, ...]
    conditions: dict[str, Condition]
    claims: tuple[Claim, ...]
    sensitivity: tuple[Sensitivity, ...]
    seeds_agree: int = 1  # a pooled verdict holds only if this many seeds' effects agree
    power_target: float = 0.8  # `--plan-runs`: the power each confirmatory claim must reach
    max_runs: int = 200  # `--plan-runs`: more runs per seed than this is refused
    power_sims: int = 400  # `--plan-runs`: simulated studies per run count

    def only(self, ids: tuple[str, ...]) -> Protocol:
        """`--claims A,B`: these claims, the conditions they read and the sensitivity rows
        that re-test them; an id the protocol lacks is a one-line error."""
        known = {c.id for c in self.claims}
        for i in ids:
            if i not in known:
                hint = did_you_mean(i, known)
                raise ConfigError(f"--claims: the protocol has no claim {i!r}{hint}")
        claims = tuple(c for c in self.claims if c.id in ids)
        used = {n for c in claims for n in c.uses()}
        sens = tuple(
            dataclasses.replace(s, claims=tuple(c for c in s.claims if c in ids))
            for s in self.sensitivity
            if set(s.claims) & set(ids)
        )
        conds = {k: v for k, v in self.conditions.items() if k in used}
        return dataclasses.replace(self, claims=claims, conditions=conds, sensitivity=sens)

    def with_runs(self, runs: int) -> Protocol:
        """`--runs N`: every condition (and sensitivity) with N runs, for a quick look."""
        conds = {k: dataclasses.replace(c, runs=runs) for k, c in self.conditions.items()}
        sens = tuple(dataclasses.replace(s, runs=runs) for s in self.sensitivity)
        return dataclasses.replace(self, runs=runs, conditions=conds, sensitivity=sens)


def preset(name: str) -> Path:
    """The path of a protocol shipped with tartarus-py (`--preset paper`)."""
    path = resources.files("tartarus_py.study") / "presets" / f"{name}.toml"
    if not path.is_file():
        raise ConfigError(f"--preset: no preset {name!r} (shipped: paper)")
    return Path(str(path))


def _keys(where: str, table: Any, known: set[str]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table")
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(known))})"
        )
    return table


def _int(where: str, v: Any, lo: int = 1) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < lo:
        raise ConfigError(f"{where}: expected an integer >= {lo}, got {v!r}")
    return v


def _bootstrap(v: Any) -> int:
    n = _int("bootstrap", v, 100)
    if n > 100_000:  # each CI resamples this often: more would only take long
        raise ConfigError(f"bootstrap: {n} resamples is above the 100000 a CI needs at most")
    return n


def _seeds(where: str, v: Any) -> tuple[int, ...]:
    if not isinstance(v, list) or not v:
        raise ConfigError(f"{where}: expected a non-empty list of seeds")
    return tuple(_int(where, s, 0) for s in v)


def check_condition(c: Condition, seed: int = 0) -> Any:
    """The LearnConfig or SweepConfig of a condition's runs (raises ConfigError)."""
    params = dict(c.params)
    try:
        if c.experiment == "learn":
            return learn_from_mapping({**params, "runs": c.runs, "seed": seed})
        cell = {
            "nodes": (params.pop("nodes", 20),),
            "schemes": (params.pop("scheme", "bcast"),),
            "ipkts": (str(params.pop("ipkts", "10%")),),
        }
        return sweep_from_mapping({**params, **cell, "runs": c.runs, "seed": seed})
    except ConfigError as exc:
        raise ConfigError(f"condition {c.name!r}: {exc}") from None


def _condition(name: str, raw: Any, runs: int) -> Condition:
    where = f"conditions.{name}"
    t = _keys(where, raw, _CONDITION)
    exp = t.get("experiment")
    if exp not in EXPERIMENTS:
        raise ConfigError(f"{where}: experiment must be one of {', '.join(EXPERIMENTS)}")
    params = t.get("params", {})
    if not isinstance(params, dict):
        raise ConfigError(f"{where}.params: expected a table")
    for k in params:
        if k in OWNED:
            raise ConfigError(f"{where}.params: {k!r} is set by the study, not by a condition")
    count = _int(f"{where}.runs", t.get("runs", runs))
    cond = Condition(name, exp, tuple(sorted(params.items())), count)
    check_condition(cond)
    return cond


def _claim(i: int, raw: Any, conditions: dict[str, Condition]) -> Claim:
    t = _keys(f"claims[{i}]", raw, _CLAIM)
    where = f"claim {t.get('id', i)!r}"
    for req in ("id", "hypothesis", "metric", "test"):
        if not isinstance(t.get(req), str) or not t[req]:
            raise ConfigError(f"{where}: missing {req!r}")
    if t["test"] not in TESTS:
        raise ConfigError(f"{where}: unknown test {t['test']!r} (known: {', '.join(TESTS)})")
    fields = {k: v for k, v in t.items() if k != "note"}
    for k in ("paper", "a", "b", "alternative", "status", "factor"):
        if k in fields and not isinstance(fields[k], str):
            raise ConfigError(f"{where}: {k} must be a string")
    for k in ("structural", "unpowered"):
        if k in fields and not isinstance(fields[k], bool):
            raise ConfigError(f"{where}: {k} must be true or false")
    if "power" in fields and not (
        isinstance(fields["power"], (int, float))
        and not isinstance(fields["power"], bool)
        and 0 <= fields["power"] <= 1
    ):
        raise ConfigError(f"{where}: power must be a number in [0, 1]")
    for k in ("controls", "conditions", "structural_controls"):
        if k in fields:
            if not isinstance(fields[k], list) or not all(isinstance(n, str) for n in fields[k]):
                raise ConfigError(f"{where}: {k} must be a list of condition names")
            fields[k] = tuple(fields[k])
    for k in ("min_rate", "mu", "absent"):
        if k in fields and (isinstance(fields[k], bool) or not isinstance(fields[k], (int, float))):
            raise ConfigError(f"{where}: {k} must be a number")
        if k in fields:
            fields[k] = float(fields[k])
    only = {"controls": "rate", "min_rate": "rate", "mu": "one-sample"}
    only |= {"structural_controls": "rate"}
    only |= {"conditions": "trend", "factor": "trend"}
    for k, test in only.items():
        if k in fields and fields["test"] != test:
            raise ConfigError(f"{where}: {k} is for a {test} test, not {fields['test']}")
    if fields["test"] == "one-sample" and "mu" not in fields:
        raise ConfigError(f"{where}: a one-sample test needs 'mu', the constant")
    fields.setdefault("paper", "")
    try:
        claim = Claim(**fields)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    if claim.alternative not in ("greater", "less"):
        raise ConfigError(f"{where}: alternative must be greater or less")
    if claim.status not in ("confirmatory", "exploratory"):
        raise ConfigError(f"{where}: status must be confirmatory or exploratory")
    need = {"paired": "ab", "unpaired": "ab", "one-sample": "a", "rate": "a", "trend": ""}
    for k in need[claim.test]:
        if not getattr(claim, k):
            raise ConfigError(f"{where}: a {claim.test} test needs {k!r}")
    if claim.test == "trend" and (len(claim.conditions) < 2 or not claim.factor):
        raise ConfigError(f"{where}: a trend test needs 'conditions' (two or more) and 'factor'")
    for name in claim.structural_controls:
        if name not in claim.controls:
            raise ConfigError(f"{where}: structural control {name!r} is not one of its controls")
    for name in claim.uses():
        if name not in conditions:
            raise ConfigError(f"{where}: unknown condition {name!r}")
        exp = conditions[name].experiment
        if measure(claim.metric, exp) is None:
            raise ConfigError(f"{where}: unknown metric {claim.metric!r} for {exp} runs")
    if not 0 < claim.min_rate <= 1:
        raise ConfigError(f"{where}: min_rate must be in (0, 1]")
    for name in claim.conditions:
        value = dict(conditions[name].params).get(claim.factor)
        try:
            float(str(value).rstrip("%"))
        except ValueError:
            raise ConfigError(
                f"{where}: condition {name!r} sets no number for the trend's factor "
                f"{claim.factor!r}"
            ) from None
    return claim


def _sensitivity(i: int, raw: Any, claims: dict[str, Claim], runs: int) -> Sensitivity:
    t = _keys(f"sensitivity[{i}]", raw, _SENSITIVITY)
    where = f"sensitivity[{i}]"
    if not isinstance(t.get("param"), str) or not isinstance(t.get("values"), list):
        raise ConfigError(f"{where}: needs 'param' and a list of 'values'")
    if not t["values"]:
        raise ConfigError(f"{where}: 'values' is empty")
    if t["param"] in OWNED:
        raise ConfigError(f"{where}: {t['param']!r} is set by the study, not varied by it")
    names = t.get("claims", [])
    if not isinstance(names, list) or not names:
        raise ConfigError(f"{where}: needs a list of 'claims'")
    for n in names:
        if n not in claims:
            raise ConfigError(f"{where}: unknown claim {n!r}")
    return Sensitivity(
        t["param"], tuple(t["values"]), tuple(names), _int(f"{where}.runs", t.get("runs", runs))
    )


def parse_protocol(data: dict[str, Any], where: str = "protocol") -> Protocol:
    """A checked Protocol from the TOML document's tables."""
    t = _keys(where, data, _TOP)
    runs = _int("runs", t.get("runs", 20))
    seeds = _keys("seeds", t.get("seeds", {}), _SEEDS)
    dev = _seeds("seeds.development", seeds.get("development", [0]))
    conf = _seeds("seeds.confirmation", seeds.get("confirmation"))
    overlap = sorted(set(dev) & set(conf))
    if overlap:
        raise ConfigError(
            f"seeds: confirmation seed {overlap[0]} was used in development; confirm on seeds "
            "no development run used"
        )
    alpha = t.get("alpha", 0.05)
    if not isinstance(alpha, float) or not 0 < alpha < 1:
        raise ConfigError(f"alpha: expected a number in (0, 1), got {alpha!r}")
    raw_conditions = _keys("conditions", t.get("conditions", {}), set(t.get("conditions", {})))
    conditions = {n: _condition(n, c, runs) for n, c in raw_conditions.items()}
    raw_claims = t.get("claims", [])
    if not isinstance(raw_claims, list) or not raw_claims:
        raise ConfigError("claims: expected at least one [[claims]] table")
    claims = tuple(_claim(i, c, conditions) for i, c in enumerate(raw_claims))
    by_id = {c.id: c for c in claims}
    if len(by_id) < len(claims):
        raise ConfigError("claims: two claims share an id")
    sens = tuple(_sensitivity(i, s, by_id, runs) for i, s in enumerate(t.get("sensitivity", [])))
    verdict = _keys("verdict", t.get("verdict", {}), _VERDICT)
    agree = _int("verdict.seeds_agree", verdict.get("seeds_agree", 1))
    if agree > len(conf):
        raise ConfigError(
            f"verdict.seeds_agree: {agree} seeds must agree, but there are {len(conf)} "
            "confirmation seeds"
        )
    pw = _keys("power", t.get("power", {}), _POWER)
    target = pw.get("target", 0.8)
    if isinstance(target, bool) or not isinstance(target, (int, float)) or not 0 < target < 1:
        raise ConfigError(f"power.target: expected a number in (0, 1), got {target!r}")
    protocol = Protocol(
        name=str(t.get("name", where)),
        description=str(t.get("description", "")),
        alpha=alpha,
        bootstrap=_bootstrap(t.get("bootstrap", 2000)),
        runs=runs,
        development=dev,
        confirmation=conf,
        conditions=conditions,
        claims=claims,
        sensitivity=sens,
        seeds_agree=agree,
        power_target=float(target),
        max_runs=_int("power.max_runs", pw.get("max_runs", 200)),
        power_sims=_int("power.sims", pw.get("sims", 400), 50),
    )
    for s in sens:  # every varied condition must still be a valid one
        for claim in (by_id[n] for n in s.claims):
            for name in claim.uses():
                for v in s.values:
                    check_condition(conditions[name].with_param(s.param, v))
    return protocol


def load_protocol(path: str | Path) -> Protocol:
    """Read and check a protocol file (one-line ConfigError on anything wrong)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ConfigError(f"protocol {str(p)!r}: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"protocol {str(p)!r}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(f"protocol {str(p)!r}: nests too deep to read") from None
    return parse_protocol(data, p.stem)
