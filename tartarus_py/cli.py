"""The `tartarus` command: `emulate` runs the sharing sweep, `learn` trains robots in the
arena, `plot` redraws a results folder's figures.

Every flag of `emulate` comes from `tartarus_py.config` (one definition per parameter); a
`--config FILE.toml` uses the same names, and flags override it. User errors (bad values,
unknown keys, an unwritable --out) exit with status 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
from pathlib import Path
from typing import Any, NoReturn

from tartarus_py import __version__
from tartarus_py.config import (
    LEARN_CONFIG_FIELDS,
    LEARN_FIELDS,
    LEARN_TABLE,
    RUN_FIELDS,
    SWEEP_FIELDS,
    ZENOH_FIELDS,
    ConfigError,
    LearnConfig,
    SweepConfig,
    learn_from_mapping,
    load_toml,
    sweep_from_mapping,
)

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise ConfigError(f"{self.prog}: {message}")


def _help(f: Any) -> str:
    default = f.default
    if isinstance(default, tuple):
        default = ",".join(map(str, default))
    text = f.metadata["help"]
    if default not in ("", None):
        text += f" (default: {default})"
    return text.replace("%", "%%").replace("%%%%", "%%")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tartarus",
        description="tartarus-py: distributed embodied evolution "
        "of robot swarms (broadcast vs Intelligent Packet Migration).",
    )
    parser.add_argument("--version", action="version", version=f"tartarus-py {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    emu = sub.add_parser(
        "emulate",
        help="run the sharing emulator sweep",
        description="Run the sharing sweep: for each N, scheme and iPkt count, "
        "--runs runs; write config.toml, runs.jsonl, summary.csv and the figure.",
    )
    _config_flag(emu)
    emu.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_fields(emu.add_argument_group("sweep"), SWEEP_FIELDS)
    _add_fields(emu.add_argument_group("run parameters (DESIGN.md §4–§7)"), RUN_FIELDS)
    _add_fields(emu.add_argument_group("zenoh backend: router, security"), ZENOH_FIELDS)
    emu.set_defaults(func=_emulate)

    learn = sub.add_parser(
        "learn",
        help="train the immune learner (or the single-controller baseline) in the arena",
        description="Train robots in the simulated arena on scenario S1, S2 or S3 for --runs "
        "runs, then test them; write config.toml, runs.jsonl, events.jsonl, summary.csv and "
        "the figures (evolution-selection curve, repertoire, test trajectory).",
    )
    _config_flag(learn)
    learn.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_fields(learn.add_argument_group("runs"), LEARN_CONFIG_FIELDS)
    _add_fields(learn.add_argument_group("run parameters (DESIGN.md §8, §9)"), LEARN_FIELDS)
    learn.set_defaults(func=_learn)

    node = sub.add_parser(
        "node",
        help="run one node process of a zenoh run (what the launcher starts, what a robot runs)",
        description="Join the zenoh router at --connect, fetch run RUN's parameters from its "
        "controller, and run node ID until the controller stops the run. Needs the swarm key "
        "(--swarm-key-file or $TARTARUS_SWARM_KEY).",
    )
    node.add_argument("--run", help="the run id (as the launcher prints it)")
    node.add_argument("--id", required=True, type=int, help="this node's id, 0..N-1")
    _config_flag(node)
    _add_fields(node.add_argument_group("zenoh"), ZENOH_FIELDS)
    robot = node.add_argument_group(
        "a learning robot (--body): the immune learner on a body, sharing over --connect"
    )
    robot.add_argument(
        "--body",
        choices=("nxt", "sim"),
        help="run a learning robot: 'nxt' (a LEGO NXT through nxt-python) or 'sim' (an arena)",
    )
    robot.add_argument(
        "--nxt-device",
        default="",
        help="the brick's device file (/dev/rfcomm0, or the emulator's pty); default: find "
        "one over USB or Bluetooth",
    )
    robot.add_argument("--period", type=float, default=0.1, help="control period, s (default 0.1)")
    robot.add_argument("--swarm", default="swarm", help="the swarm's name in zenoh keys")
    robot.add_argument("--seed", type=int, default=0, help="the robot's seed (default 0)")
    robot.add_argument("--out", default="", help="results folder (default: results/robot-<id>-…)")
    _add_fields(robot, LEARN_FIELDS)  # --robots: the swarm's size
    node.set_defaults(func=_node)

    emu_nxt = sub.add_parser(
        "nxt-emulator",
        help="an emulated NXT brick on a pseudo-terminal, for nxt-python's devfile backend",
        description="Serve the NXT direct-command protocol on a new pseudo-terminal, backed by "
        "the arena simulator; print the device path to give nxt-python (or --nxt-device), then "
        "serve until Ctrl-C or SIGTERM.",
        add_help=False,
    )
    emu_nxt.set_defaults(func=None)

    router = sub.add_parser(
        "router",
        help="run a zenoh router for swarms across machines",
        description="Run a zenoh router on --listen (with the authentication, TLS and access "
        "rules of the config file) until Ctrl-C or SIGTERM; print where it listens.",
    )
    _config_flag(router)
    _add_fields(router.add_argument_group("zenoh"), ZENOH_FIELDS)
    router.set_defaults(func=_router)

    plot = sub.add_parser("plot", help="redraw the figure of a results folder from runs.jsonl")
    plot.add_argument("dir", metavar="DIR", help="a results folder written by `tartarus emulate`")
    plot.set_defaults(func=_plot)
    return parser


def _config_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--config",
        metavar="FILE.toml",
        help="read parameters from a TOML file "
        "(keys are the flag names); flags given here override it",
    )


def _add_fields(group: Any, fields: tuple) -> None:
    for f in fields:
        group.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f.name,
            default=argparse.SUPPRESS,
            metavar=f.name.upper(),
            help=_help(f),
        )


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["nxt-emulator"]:  # its own small argparse (scenarios/nxt_emulator.py)
        from tartarus_py.scenarios.nxt_emulator import main as emulator_main

        return emulator_main(argv[1:])
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.func(args)
    except ConfigError as exc:
        print(f"tartarus: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("tartarus: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (`tartarus emulate | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def _resolve(args: argparse.Namespace) -> SweepConfig:
    values: dict[str, Any] = {}
    if args.config:
        values.update({k.replace("-", "_"): v for k, v in load_toml(args.config).items()})
    names = {f.name for f in SWEEP_FIELDS + RUN_FIELDS + ZENOH_FIELDS}
    values.update({k: v for k, v in vars(args).items() if k in names})
    return sweep_from_mapping(values)


def _zenoh_settings(args: argparse.Namespace) -> Any:
    from tartarus_py.config import zenoh_from_mapping

    values: dict[str, Any] = {}
    if args.config:
        values.update(load_toml(args.config))
    values.update({k: v for k, v in vars(args).items() if k in {f.name for f in ZENOH_FIELDS}})
    return zenoh_from_mapping(values)


def _robot(args: argparse.Namespace, z: Any) -> int:
    from tartarus_py.keys import valid_run_id
    from tartarus_py.learn import resolve
    from tartarus_py.robot_node import RobotArgs
    from tartarus_py.robot_node import main as robot_main
    from tartarus_py.zsession import ZenohError, swarm_key

    values = {k: v for k, v in vars(args).items() if k in {f.name for f in LEARN_FIELDS}}
    params = learn_from_mapping(values).params
    if params.controller == "both":
        raise ConfigError("--controller: a robot runs one controller, immune or single")
    params = resolve(params, params.controller)
    if not valid_run_id(args.swarm):
        raise ConfigError(f"--swarm {args.swarm!r}: 1-64 letters, digits, '.', '_' or '-'")
    if not (args.period >= 0 and args.period < 60):
        raise ConfigError(f"--period {args.period} must be in [0, 60) seconds")
    key = None
    if z.connect:
        try:
            key = swarm_key(z)
        except ZenohError as exc:
            raise ConfigError(str(exc)) from None
        if key is None:
            raise ConfigError(
                "sharing needs the swarm key: --swarm-key-file or $TARTARUS_SWARM_KEY"
            )
    out = args.out or str(_default_out(f"robot-{args.id}-"))
    return robot_main(
        RobotArgs(
            params,
            out,
            args.id,
            args.body,
            args.nxt_device,
            args.period,
            args.seed,
            args.swarm,
            z,
            key,
        )
    )


def _node(args: argparse.Namespace) -> int:
    from tartarus_py.backends.zenoh_node import NodeArgs
    from tartarus_py.backends.zenoh_node import main as node_main
    from tartarus_py.keys import valid_run_id
    from tartarus_py.zsession import ZenohError, swarm_key

    z = _zenoh_settings(args)
    if args.id < 0:
        raise ConfigError(f"--id {args.id} must be 0 or more")
    if args.body:
        return _robot(args, z)
    if not args.run:
        raise ConfigError("tartarus node needs --run RUN (or --body for a learning robot)")
    if not z.connect:
        raise ConfigError("tartarus node needs --connect ENDPOINT (the router to join)")
    if not valid_run_id(args.run):
        raise ConfigError(f"--run {args.run!r} is not a run id")
    if args.id < 0:
        raise ConfigError(f"--id {args.id} must be 0 or more")
    try:
        key = swarm_key(z)
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
    if key is None:
        raise ConfigError("a node needs the swarm key: --swarm-key-file or $TARTARUS_SWARM_KEY")
    node_main(NodeArgs(z.connect, args.run, args.id, key, z, z.user, z.password), launched=False)
    return 0


def _router(args: argparse.Namespace) -> int:
    import signal
    import threading

    from tartarus_py.zsession import ZenohError, open_session, router_config, router_locators

    z = _zenoh_settings(args)
    try:
        session = open_session(router_config(z))
    except ZenohError as exc:
        raise ConfigError(str(exc)) from None
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        print("tartarus router: listening on " + " ".join(router_locators(session)), flush=True)
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        session.close()
    return 0


def _progress(desc: str, quiet: bool) -> Any:
    """A progress bar factory (total, already done) -> bar, on stderr."""
    from tqdm import tqdm

    def bar(total: int, done: int) -> Any:
        return tqdm(
            total=total,
            initial=done,
            unit="run",
            file=sys.stderr,
            disable=quiet,
            desc=desc,
            dynamic_ncols=True,
        )

    return bar


def _default_out(prefix: str = "") -> Path:
    stamp = prefix + time.strftime("%Y%m%d-%H%M%S")
    out = Path("results") / stamp
    k = 1
    while out.exists():
        k += 1
        out = Path("results") / f"{stamp}-{k}"
    return out


def _resolve_learn(args: argparse.Namespace) -> LearnConfig:
    values: dict[str, Any] = {}
    if args.config:
        values.update(
            {k.replace("-", "_"): v for k, v in load_toml(args.config, set(LEARN_TABLE)).items()}
        )
    values.update({k: v for k, v in vars(args).items() if k in LEARN_TABLE})
    return learn_from_mapping(values)


def _learn(args: argparse.Namespace) -> int:
    from tartarus_py.learn_sweep import plan_learn, run_learn_sweep
    from tartarus_py.workers import WorkerDied

    cfg = _resolve_learn(args)
    plan_learn(cfg)  # every parameter checked before anything is written
    out = Path(cfg.out) if cfg.out else _default_out("learn-")
    if cfg.backend == "zenoh":
        return _learn_swarm(cfg, out)

    progress = _progress(f"learn {cfg.params.scenario}", args.quiet)

    resume = f"finished runs are in {out / 'runs.jsonl'}; run the same command with --out {out}"
    try:
        rows, events = run_learn_sweep(cfg, out, progress)
    except KeyboardInterrupt:
        print(f"tartarus: interrupted; {resume} to resume", file=sys.stderr)
        return 130
    except WorkerDied as exc:
        print(f"tartarus: error: {exc}; {resume} to resume", file=sys.stderr)
        return 1
    _write_learn_outputs(rows, events, out)
    print(
        f"\nresults: {out}/  (config.toml, runs.jsonl, events.jsonl, summary.csv, "
        "evolution.png, repertoire.png, trajectory.png)"
    )
    return 0


def _learn_swarm(cfg: LearnConfig, out: Path) -> int:
    from tartarus_py.robot_swarm import run_swarm

    try:
        results = run_swarm(cfg, out)
    except KeyboardInterrupt:
        print("tartarus: interrupted", file=sys.stderr)
        return 130
    print(
        f"{'run':>3}  {'robot':>5}  {'antibodies':>10}  {'received':>8}  {'from':>8}  "
        f"{'adopted':>7}  {'test reward':>11}"
    )
    for r in results:
        src = ",".join(map(str, r["sources"])) or "-"
        print(
            f"{r['run']:>3}  {r['robot']:>5}  {r['antibodies']:>10}  {r['received']:>8}  "
            f"{src:>8}  {r['adopted']:>7}  {r['test_reward']:>11.2f}"
        )
    print(f"\nresults: {out}/  (swarm.json; run-*/robot-*/events.jsonl, result.json)")
    return 0


def _write_learn_outputs(
    rows: list[dict[str, Any]], events: list[dict[str, Any]], out: Path
) -> None:
    from tartarus_py.analysis.immune import check_learning_claims, measures_table
    from tartarus_py.analysis.learn_plots import (
        evolution_figure,
        repertoire_figure,
        trajectory_figure,
    )
    from tartarus_py.scenarios.arena import ArenaConfig

    table = measures_table(rows)
    with open(out / "summary.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(table)
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    print("Testing phase, means over runs (reward per step; shares of the test time):")
    print("\n".join(lines))
    claims = check_learning_claims(rows, events)
    if claims:
        print("\nClaims (DESIGN.md §10), over these runs:")
        for c in claims:
            print("  " + c.line())
    # Figures of the first run's first robot, the immune learner's if there is one.
    first = min(rows, key=lambda r: (r["controller"] != "immune", r["run"]))
    ctrl, run = first["controller"], first["run"]
    evs = [e for e in events if e["controller"] == ctrl and e["run"] == run and e["robot"] == 0]
    name = f"{first['scenario'].upper()}, {ctrl}, run {run}, robot 0"
    evolution_figure(evs, out / "evolution", title=f"Evolution and selection ({name})")
    robot = first["robots_detail"][0]
    if robot["repertoire"]:
        repertoire_figure(
            robot["repertoire"],
            first["epsilon"],
            out / "repertoire",
            title=f"Repertoire in epitope space ({name}, ε = {first['epsilon']:g})",
        )
    trajectory_figure(
        robot["test"], ArenaConfig().size, out / "trajectory", title=f"Testing phase ({name})"
    )


def _emulate(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.stats import check_claims
    from tartarus_py.sweep import run_sweep
    from tartarus_py.workers import WorkerDied
    from tartarus_py.zsession import ZenohError

    cfg = _resolve(args)
    out = Path(cfg.out) if cfg.out else _default_out()

    progress = _progress("emulate", args.quiet)

    resume = f"finished runs are in {out / 'runs.jsonl'}; run the same command with --out {out}"
    try:
        rows = run_sweep(cfg, out, progress)
    except KeyboardInterrupt:
        print(f"tartarus: interrupted; {resume} to resume", file=sys.stderr)
        return 130
    except WorkerDied as exc:
        print(f"tartarus: error: {exc}; {resume} to resume", file=sys.stderr)
        return 1
    except ZenohError as exc:
        print(f"tartarus: error: {exc}", file=sys.stderr)
        return 2
    summary = _write_outputs(rows, out)
    print(format_summary(summary))
    claims = check_claims(rows)
    if claims:
        print("\nClaims (DESIGN.md §10), over the runs of each cell:")
        for c in claims:
            print("  " + c.line())
    print(f"\nresults: {out}/  (config.toml, runs.jsonl, summary.csv, figure.png, figure.svg)")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from tartarus_py.analysis.store import LEARN_REQUIRED, read_runs

    out = Path(args.dir)
    runs = out / "runs.jsonl"
    if not runs.is_file():
        raise ConfigError(f"{str(runs)!r} does not exist")
    if (out / "events.jsonl").is_file():  # a `tartarus learn` folder
        from tartarus_py.learn_sweep import read_events

        rows = read_runs(runs, LEARN_REQUIRED)
        if not rows:
            raise ConfigError(f"{str(runs)!r} holds no complete run")
        _write_learn_outputs(rows, read_events(out / "events.jsonl"), out)
        print(f"figures: {out}/evolution.png, repertoire.png, trajectory.png")
        return 0
    rows = read_runs(runs)
    if not rows:
        raise ConfigError(f"{str(runs)!r} holds no complete run")
    try:
        _write_outputs(rows, out)
    except OSError as exc:
        raise ConfigError(f"cannot write into {str(out)!r}: {exc.strerror}") from None
    print(f"figure: {out / 'figure.png'}, {out / 'figure.svg'}")
    return 0


def _write_outputs(rows: list[dict[str, Any]], out: Path) -> list[dict[str, Any]]:
    from tartarus_py.analysis.plots import draw_figure
    from tartarus_py.analysis.stats import summarize

    summary = summarize(rows)
    with open(out / "summary.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(summary[0]))
        writer.writeheader()
        writer.writerows(summary)
    counting = rows[0].get("counting", "unicast")
    draw_figure(
        rows,
        out / "figure",
        title=f"Broadcast vs Intelligent Packet Migration "
        f"({counting} counting, until {rows[0].get('until', 'converged')})",
    )
    return summary


def _pm(mean: float | None, sd: float | None, digits: int = 1) -> str:
    if mean is None:
        return "—"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def format_summary(summary: list[dict[str, Any]]) -> str:
    head = (
        "N",
        "scheme",
        "iPkts",
        "runs",
        "γ_avg ± sd",
        "η ± sd",
        "censored",
        "t_first",
        "kB/node",
        "mJ/node",
    )
    lines = [head]
    for s in summary:
        lines.append(
            (
                str(s["nodes"]),
                s["label"],
                str(s["ipkts"]),
                str(s["runs"]),
                _pm(s["gamma_mean"], s["gamma_sd"]),
                _pm(s["eta_mean"], s["eta_sd"]),
                f"{s['censored']}/{s['runs']}",
                "—" if s["t_first_mean"] is None else f"{s['t_first_mean']:.1f}",
                f"{s['bytes_per_node'] / 1000:.1f}",
                f"{s['energy_j_per_node'] * 1000:.2f}",
            )
        )
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    text = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text)
