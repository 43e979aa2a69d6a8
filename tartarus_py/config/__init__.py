"""Every parameter, defined once (docs/architecture.md, "Config"): `fields` says how a parameter
is defined; `emulate`, `learn` and `zenoh` hold the parameters by topic; `files` reads and
writes config files. Everything is re-exported here."""

from tartarus_py.config.emulate import (
    AXES,
    SCHEMES,
    RunParams,
    SweepConfig,
    parse_ipkts,
    resolve_ipkts,
)
from tartarus_py.config.fields import ConfigError, convert
from tartarus_py.config.files import (
    EMULATE_TABLE,
    ENVIRONMENT,
    LEARN_CONFIG_FIELDS,
    LEARN_FIELDS,
    LEARN_TABLE,
    RUN_FIELDS,
    SWEEP_FIELDS,
    ZENOH_FIELDS,
    learn_from_mapping,
    learn_to_toml_mapping,
    load_toml,
    sweep_from_mapping,
    to_toml_mapping,
    zenoh_from_mapping,
)
from tartarus_py.config.learn import BODIES, SCENARIO_NAMES, SHARINGS, LearnConfig, LearnParams
from tartarus_py.config.zenoh import ZenohSettings

__all__ = [
    "AXES",
    "BODIES",
    "EMULATE_TABLE",
    "ENVIRONMENT",
    "LEARN_CONFIG_FIELDS",
    "LEARN_FIELDS",
    "LEARN_TABLE",
    "RUN_FIELDS",
    "SCENARIO_NAMES",
    "SCHEMES",
    "SHARINGS",
    "SWEEP_FIELDS",
    "ZENOH_FIELDS",
    "ConfigError",
    "LearnConfig",
    "LearnParams",
    "RunParams",
    "SweepConfig",
    "ZenohSettings",
    "convert",
    "learn_from_mapping",
    "learn_to_toml_mapping",
    "load_toml",
    "parse_ipkts",
    "resolve_ipkts",
    "sweep_from_mapping",
    "to_toml_mapping",
    "zenoh_from_mapping",
]
