import re

import pytest

from tartarus_py.config import (
    ConfigError,
    RunParams,
    SweepConfig,
    load_toml,
    resolve_ipkts,
    sweep_from_mapping,
    to_toml_mapping,
)


def test_defaults_are_the_papers_sweep():
    cfg = SweepConfig()
    assert cfg.nodes == (20, 40, 80)
    assert cfg.schemes == ("bcast", "ipkt")
    assert [resolve_ipkts(cfg.ipkts, n) for n in cfg.nodes] == [(1, 2, 4), (2, 4, 8), (4, 8, 16)]
    assert cfg.runs == 10 and cfg.params.iterations == 2000 and cfg.params.rewire_every == 5
    assert cfg.params.max_degree == 5 and cfg.params.counting == "unicast"


def test_ipkts_counts_and_percentages():
    assert resolve_ipkts(("3", "50%"), 10) == (3, 5)
    assert resolve_ipkts(("1%",), 20) == (1,)  # at least one iPkt
    assert resolve_ipkts(("1%", "2%"), 20) == (1,)  # equal counts run once
    with pytest.raises(ConfigError, match="200%"):
        resolve_ipkts(("200%",), 20)
    with pytest.raises(ConfigError, match="at most one per node"):
        resolve_ipkts(("30",), 20)
    with pytest.raises(ConfigError):
        resolve_ipkts(("x%",), 20)


@pytest.mark.parametrize(
    "values, message",
    [
        ({"nodes": "0"}, "--nodes: 0 is out of range"),
        ({"nodes": "-3"}, "--nodes: -3 is out of range"),
        ({"nodes": "abc"}, "--nodes: expected a whole number"),
        ({"nodes": "20,,40"}, "--nodes: expected a comma-separated list"),
        ({"runs": "0"}, "--runs: 0 is out of range"),
        ({"schemes": "bcast,flood"}, "--schemes: unknown value 'flood'"),
        ({"policy": "greedy"}, "--policy: unknown value 'greedy'"),
        ({"ipkts": "200%"}, "--ipkts: '200%'"),
        ({"tolerance": "nan"}, "--tolerance: expected a finite number"),
        ({"iterations": 2.5}, "--iterations: expected a whole number"),
        ({"colour": "red"}, "unknown parameter 'colour'"),
        ({"sigma_min": "5"}, "sigma-min"),
    ],
)
def test_bad_values_are_one_line_config_errors(values, message):
    with pytest.raises(ConfigError) as exc:
        sweep_from_mapping(values)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)


def test_toml_round_trip(tmp_path):
    import tomli_w

    cfg = sweep_from_mapping({"nodes": "20,40", "rewire-every": "3", "policy": "random"})
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(to_toml_mapping(cfg)))
    again = sweep_from_mapping(load_toml(path))
    assert again == cfg
    assert again.params == RunParams(rewire_every=3.0, policy="random")


@pytest.mark.parametrize(
    "text, message",
    [
        ("nodes = [20, 40", "is not valid TOML"),
        ("colour = 'red'", "unknown key 'colour'$"),  # nothing close: no guess
        ("run = 3", "unknown key 'run'; did you mean 'runs'?"),
        ("rewire_evry = 3", "unknown key 'rewire_evry'; did you mean 'rewire_every'?"),
        ("[extra]\nnodes = 1", "unknown table [extra]"),
    ],
)
def test_bad_toml(tmp_path, text, message):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("?", r"\?")):
        load_toml(path)


def test_a_scalar_where_a_list_is_expected_is_a_list_of_one(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("nodes = 60\n")
    assert sweep_from_mapping(load_toml(path)).nodes == (60,)
    assert sweep_from_mapping({"nodes": 60}).nodes == (60,)  # the API's nodes=60
    import numpy as np

    assert sweep_from_mapping({"nodes": np.int64(8)}).nodes == (8,)  # a numpy scalar too
    path.write_text("nodes = true\n")  # a bool is no number of nodes
    with pytest.raises(ConfigError, match="--nodes: expected a comma-separated list"):
        sweep_from_mapping(load_toml(path))


def test_toml_values_are_type_checked(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('nodes = ["a"]\n')
    with pytest.raises(ConfigError, match="--nodes: expected a whole number"):
        sweep_from_mapping(load_toml(path))
    path.write_text("runs = true\n")
    with pytest.raises(ConfigError, match="--runs"):
        sweep_from_mapping(load_toml(path))


# --- secrets (issue 11, point 7) -------------------------------------------------------------


def test_a_password_never_shows_in_a_repr():
    from tartarus_py.config import ZenohSettings

    z = ZenohSettings(password="hunter2", node_password="swordfish")
    assert "hunter2" not in repr(z) and "swordfish" not in repr(z)


def test_passwords_come_from_a_private_file_or_the_environment(tmp_path, monkeypatch):
    from tartarus_py.config import ZenohSettings

    secret = tmp_path / "pw"
    secret.write_text("hunter2\n")
    secret.chmod(0o600)
    assert ZenohSettings(password_file=str(secret)).password == "hunter2"
    monkeypatch.setenv("TARTARUS_NODE_PASSWORD", "swordfish")
    assert ZenohSettings().node_password == "swordfish"
    assert ZenohSettings(node_password="given").node_password == "given"  # a flag wins
    secret.chmod(0o644)
    with pytest.raises(ConfigError, match="readable by group or others .*chmod 600"):
        ZenohSettings(password_file=str(secret))
    with pytest.raises(ConfigError, match="cannot be read"):
        ZenohSettings(password_file=str(tmp_path / "missing"))


def test_a_tls_setting_with_a_plain_endpoint_is_refused():
    from tartarus_py.config import ZenohSettings

    with pytest.raises(ConfigError, match="non-TLS endpoint would mean plaintext"):
        ZenohSettings(tls_root_ca="/ca.pem", connect="tcp/10.0.0.1:7447")
    with pytest.raises(ConfigError, match="--listen private"):
        ZenohSettings(tls_cert="/c.pem", tls_key="/k.pem")  # the default: a unix socket
    with pytest.raises(ConfigError, match="--listen tcp/"):
        ZenohSettings(tls_cert="/c.pem", tls_key="/k.pem", listen="tcp/127.0.0.1:0")
    # a client's own certificate (mutual TLS) with a tls/ router: fine
    ZenohSettings(tls_cert="/c.pem", tls_key="/k.pem", connect="tls/10.0.0.1:7447")
    ZenohSettings(tls_root_ca="/ca.pem", connect="tls/10.0.0.1:7447")  # fine
    ZenohSettings(tls_cert="/c.pem", tls_key="/k.pem", listen="tls/127.0.0.1:0")


def test_a_swarm_key_file_others_can_read_is_refused(tmp_path):
    from tartarus_py.backends.zenoh.session import ZenohError, swarm_key
    from tartarus_py.config import ZenohSettings

    key = tmp_path / "swarm.key"
    key.write_text("ab" * 32)
    key.chmod(0o640)
    with pytest.raises(ZenohError, match="readable by group or others"):
        swarm_key(ZenohSettings(swarm_key_file=str(key)))
    key.chmod(0o600)
    assert swarm_key(ZenohSettings(swarm_key_file=str(key))) == bytes.fromhex("ab" * 32)


def test_files_nested_thousands_deep_are_one_line_not_a_recursion_error(tmp_path):
    from tartarus_py.config import ConfigError
    from tartarus_py.config.files import load_toml
    from tartarus_py.study.protocol import load_protocol

    deep = tmp_path / "deep.toml"
    deep.write_text("nodes = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match="nests too deep to read"):
        load_toml(deep)
    with pytest.raises(ConfigError, match="nests too deep to read"):
        load_protocol(deep)


@pytest.mark.parametrize(
    "argv",
    [
        ["router", "--listen", "garbage"],
        ["emulate", "--backend", "zenoh", "--listen", "tcp/127.0.0.1"],
        ["emulate", "--backend", "zenoh", "--connect", "garbage"],
        ["watch", "--connect", "tcp/host:99999"],
        ["host", "--connect", "garbage", "--slots", "1"],
        ["node", "--connect", "tcpp/127.0.0.1:7447"],
    ],
)
def test_an_endpoint_zenoh_would_refuse_is_one_line_before_zenoh_sees_it(argv, capsys, tmp_path):
    from tartarus_py.cli import main

    assert main([*argv, "--out", str(tmp_path / "o")] if argv[0] == "emulate" else argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not an endpoint" in err, err
    assert not (tmp_path / "o").exists()


def test_watch_is_a_port_a_bare_flag_means_8750_and_a_sim_sweep_refuses_it():
    from tartarus_py.cli import build_parser
    from tartarus_py.config import learn_from_mapping

    for command in ("emulate", "learn"):
        args = build_parser().parse_args([command, "--watch"])
        assert args.watch == "8750"
        assert build_parser().parse_args([command, "--watch", "0"]).watch == "0"
    assert sweep_from_mapping({"backend": "zenoh", "watch": "8750"}).watch == 8750
    assert sweep_from_mapping({"backend": "zenoh"}).watch is None
    for make in (sweep_from_mapping, learn_from_mapping):
        with pytest.raises(ConfigError, match=r"^--watch needs --backend zenoh"):
            make({"watch": 0})
        with pytest.raises(ConfigError, match=r"^--watch: 70000 is out of range"):
            make({"backend": "zenoh", "watch": 70000})


@pytest.mark.parametrize(
    "argv, says",
    [
        (["study", "--preset", "paper", "--jobs", "-1"], r"^--jobs: -1 is out of range"),
        (["study", "--preset", "paper", "--runs", "x"], r"^--runs: expected a whole number"),
        (["watch", "--connect", "tcp/127.0.0.1:1", "--http-port", "70000"], r"^--http-port: 70000"),
        (["replay", ".", "--fps", "0"], r"^--fps: 0 is out of range"),
        (["plot", ".", "--kind", "pie"], r"^--kind: unknown value 'pie'"),
        (["merge", "a", "b"], r"^--out: name the new folder"),
        (["node", "--connect", "tcp/127.0.0.1:1", "--id", "-2"], r"^--id: -2 is out of range"),
        (["node", "--connect", "tcp/127.0.0.1:1", "--id", "x"], r"^--id: expected a whole"),
        (["router", "--node-accounts", "-1"], r"^--node-accounts: -1 is out of range"),
        (["host", "--connect", "tcp/127.0.0.1:1", "--slots", "-1"], r"^--slots: -1 is out"),
        (["nxt-emulator", "--pucks", "5000"], r"^--pucks: 5000 is out of range"),
    ],
)
def test_the_commands_flags_are_checked_by_their_one_definition(argv, says, capsys):
    from tartarus_py.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err.removeprefix("tartarus: error: ")
    assert err.count("\n") == 1 and re.search(says, err), err


def test_every_field_of_the_commands_configs_is_a_flag_of_its_command():
    import dataclasses

    from tartarus_py.cli import build_parser
    from tartarus_py.config import commands as c

    subs = build_parser()._subparsers._group_actions[0].choices
    configs = [("replay", c.ReplayConfig), ("watch", c.WatchConfig), ("study", c.StudyConfig)]
    configs += [("plot", c.PlotConfig), ("merge", c.MergeConfig), ("node", c.NodeConfig)]
    configs += [("router", c.RouterConfig), ("host", c.HostConfig)]
    configs += [("nxt-emulator", c.EmulatorConfig)]
    assert {cls.__name__ for _, cls in configs} == set(c.__all__) - {"from_values"}
    for command, cls in configs:
        flags = {o for a in subs[command]._actions for o in a.option_strings}
        for f in dataclasses.fields(cls):
            assert "--" + f.name.replace("_", "-") in flags, (command, f.name)
