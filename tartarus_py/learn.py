"""Learning runs (issue 4): robots train in the arena, then a testing phase measures the task.

A run is fixed by its `LearnSpec` (parameters, controller, run index, derived seed). Robots
each have an arena of their own and are driven by the sim backend as nodes, so antibodies
travel over the emulator's transports (codec frames, topology, accounting). `run_learn`
returns the runs.jsonl row and the per-iteration event log.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from tartarus_py import __version__
from tartarus_py.accounting import Accounting
from tartarus_py.agents.immune import ImmuneLearner, SingleLearner
from tartarus_py.backends.sim import SimBackend
from tartarus_py.codec import Codec
from tartarus_py.config import ConfigError, LearnParams
from tartarus_py.ipm.host import IPktHost
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.ipm.sharing import AntibodySharing
from tartarus_py.robot import RobotNode, Trainer
from tartarus_py.scenarios.arena import Arena, ArenaConfig, SimBody
from tartarus_py.scenarios.tasks import SCENARIOS, LightSchedule, Scenario
from tartarus_py.topology import Topology

__all__ = ["LearnSpec", "arena_config", "learn_seed", "resolve", "run_learn", "test_phase"]

# Learner parameters handed to the learners, by the names config.py defines them under.
_LEARNER_KEYS = (
    "tau",
    "recovery",
    "min_steps",
    "c_min",
    "stimulation",
    "stimulation_mode",
    "p_sharing",
    "decay",
    "p_reeval",
    "reeval",
    "sigma0",
    "sigma_min",
    "sigma_max",
    "weight_bound",
    "init_range",
    "xrep_size",
)


def learn_seed(seed: int, run: int) -> int:
    """The derived seed of run `run`: both controllers get the same arena, start and noise."""
    return int(np.random.SeedSequence([seed, 4, run]).generate_state(2, np.uint64)[0] >> 1)


@dataclass(frozen=True)
class LearnSpec:
    params: LearnParams  # resolved: epsilon, iterations and light filled in
    controller: str
    run: int
    seed: int
    run_seed: int

    @property
    def key(self) -> tuple[str, int]:
        return (self.controller, self.run)


def resolve(p: LearnParams, controller: str) -> LearnParams:
    """Fill in the scenario's defaults (ε, iterations, light) for `controller`."""
    sc = SCENARIOS[p.scenario]
    its = sc.iterations if controller == "immune" else sc.baseline_iterations
    p = dataclasses.replace(
        p,
        controller=controller,
        epsilon=sc.epsilon if p.epsilon is None else p.epsilon,
        iterations=its if p.iterations is None else p.iterations,
        light=p.light or sc.default_light(),
    )
    check_start(p)
    return p


def arena_config(sc: Scenario) -> ArenaConfig:
    """S1 is phototaxis and obstacle avoidance only: its arena has no pucks."""
    return ArenaConfig() if sc.pucks else ArenaConfig(pucks_min=0, pucks_max=0)


def check_start(p: LearnParams) -> None:
    pose = p.start_pose()
    if pose is None:
        return
    cfg = arena_config(SCENARIOS[p.scenario])
    lo, hi = cfg.robot_radius, cfg.size - cfg.robot_radius
    if not (lo <= pose[0] <= hi and lo <= pose[1] <= hi):
        raise ConfigError(
            f"--start: ({pose[0]:g}, {pose[1]:g}) is outside the arena (a robot's centre must "
            f"be within {lo:g}..{hi:g} m on each axis)"
        )


def _learner(p: LearnParams, rng: np.random.Generator, robot: int) -> Any:
    kw = {k: getattr(p, k) for k in _LEARNER_KEYS}
    if p.controller == "immune":
        return ImmuneLearner(rng, epsilon=p.epsilon, robot=robot, **kw)
    return SingleLearner(rng, robot=robot, **kw)


def run_learn(spec: LearnSpec) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """Train and test every robot of one run; return (runs.jsonl row, event records)."""
    t0 = time.perf_counter()
    p, sc = spec.params, SCENARIOS[spec.params.scenario]
    k = p.robots
    topo_ss, key_ss, robots_ss, timing_ss, light_ss = np.random.SeedSequence(spec.run_seed).spawn(5)
    light = LightSchedule(kind=p.light, seed=int(light_ss.generate_state(1)[0]))
    registry = ProgramRegistry.builtin()
    pose = p.start_pose()
    share_c = p.share_concentration * sc.max_reward * p.tau
    per_robot = robots_ss.spawn(k)
    place = np.random.default_rng(topo_ss.spawn(1)[0])
    hosts = (
        set(place.choice(k, size=p.ipkts, replace=False).tolist()) if p.sharing == "ipkt" else ()
    )
    nodes, arena_seeds = [], []
    for i in range(k):
        learner_ss, arena_ss, test_ss = per_robot[i].spawn(3)
        arena = Arena(arena_config(sc))
        body = SimBody(arena)
        body.pose = pose
        lrn = _learner(p, np.random.default_rng(learner_ss), i)
        trainer = Trainer(body, lrn, sc, light, arena.light_threshold())
        seed_i = int(arena_ss.generate_state(1)[0])
        trainer.start(seed_i)
        arena_seeds.append(int(test_ss.generate_state(1)[0]))
        host = None
        if p.sharing == "ipkt" and p.controller == "immune":
            host = IPktHost(
                i,
                lrn,
                registry,
                np.random.default_rng(learner_ss.spawn(1)[0]),
                program_params={"dwell": p.dwell, "max_dwell": 10, "trigger_fitness": share_c},
                hello_timeout=p.hello_timeout,
                sharing=AntibodySharing(lrn),
            )
        ids = tuple(j for j, h in enumerate(sorted(hosts)) if h == i)
        nodes.append(
            RobotNode(
                i,
                trainer,
                sharing=p.sharing,
                share_c=share_c,
                host=host,
                ipkt_ids=ids,
                policy=p.policy,
            )
        )
    acc = Accounting(k, p.counting)
    backend = SimBackend(
        nodes,
        Topology(
            k,
            np.random.default_rng(topo_ss),
            max_degree=p.max_degree,
            rewire=p.rewire,
            fraction=p.rewire_fraction,
        ),
        acc,
        Codec(bytes(key_ss.generate_state(8, np.uint32).view(np.uint8))),
        [np.random.default_rng(s) for s in timing_ss.spawn(k)],
        iterations=p.iterations,
        rewire_every=p.rewire_every,
        latency=p.latency,
        jitter=p.jitter,
    )
    backend.run()
    train_s = time.perf_counter() - t0
    robots, events = [], []
    for node, test_seed in zip(nodes, arena_seeds, strict=True):
        lrn = node.learner
        for rec in lrn.log:
            events.append(
                {
                    "scenario": p.scenario,
                    "controller": spec.controller,
                    "run": spec.run,
                    "robot": node.id,
                    **rec,
                }
            )
        robots.append(_robot_row(node, test_phase(node.trainer, test_seed, p, sc)))
    totals = acc.totals()
    rejected = Counter(backend.rejected)
    for node in nodes:
        rejected.update(node.rejected)
    row = {
        "scenario": p.scenario,
        "controller": spec.controller,
        "run": spec.run,
        "seed": spec.seed,
        "run_seed": spec.run_seed,
        **dataclasses.asdict(p),
        "antibodies": float(np.mean([r["antibodies"] for r in robots])),
        "test": _mean_measures([r["test"] for r in robots]),
        "robots_detail": robots,
        "sends": totals["sends"],
        "receives": totals["receives"],
        "bytes": totals["bytes_sent"],
        "by_kind": acc.by_kind(),
        "rejected": dict(sorted(rejected.items())),
        "train_s": round(train_s, 4),
        "wall_s": round(time.perf_counter() - t0, 4),
        "version": __version__,
    }
    return row, events


def _robot_row(node: RobotNode, test: dict[str, Any]) -> dict[str, Any]:
    lrn = node.learner
    return {
        "robot": node.id,
        "antibodies": len(lrn.irep),
        "repertoire": [
            {
                "id": ab.id,
                "paratope": [round(v, 4) for v in ab.paratope],
                "concentration": round(ab.concentration, 4),
                "fitness": round(ab.es.fitness, 4) if ab.evaluated else None,
                "created": ab.created,
                "selected": ab.selected,
                "origin": ab.origin,
            }
            for ab in lrn.irep
        ],
        "curve": [rec["fitness"] for rec in lrn.log],
        "steps": node.trainer.steps,
        "received": lrn.received,
        "sources": sorted(lrn.sources),
        "adopted": getattr(lrn, "adopted", 0),
        "purged": getattr(lrn, "purged", 0),
        "test": test,
    }


def _mean_measures(tests: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for cond in tests[0]:
        out[cond] = {
            m: float(np.mean([t[cond][m] for t in tests]))
            for m, v in tests[0][cond].items()
            if isinstance(v, (int, float))
        }
    return out


def test_phase(trainer: Trainer, seed: int, p: LearnParams, sc: Scenario) -> dict[str, Any]:
    """The best antibodies (or the single champion) run without evolution for `test_steps`
    control steps from each of `test_episodes` fresh placements; in S3 with the light on and
    with it off. Measures come from the arena's ground truth (DESIGN.md §9, Testing phase)
    and are means over the episodes; the path and pucks drawn are the first episode's."""
    conditions = {"on": True, "off": False} if sc.switching else {"on": True}
    out = {}
    for j, (name, on) in enumerate(conditions.items()):
        eps = [_test_once(trainer, seed + 1000 * j + e, p, sc, on) for e in range(p.test_episodes)]
        merged = dict(eps[0])
        for k, v in eps[0].items():
            if isinstance(v, (int, float)):
                merged[k] = float(np.mean([ep[k] for ep in eps]))
        out[name] = merged
    return out


def _test_once(trainer: Trainer, seed: int, p: LearnParams, sc: Scenario, on: bool) -> dict:
    body = trainer.body
    arena = body.arena
    reading = body.reset(seed)
    arena.light_on = on
    policy = trainer.learner.policy()
    near = arena.cfg.near_light
    d0 = arena.puck_light_distances()
    pucks_start = _pucks(arena)
    thr = trainer.threshold
    reward = near_steps = held = dist = 0.0
    path = []
    contacts0 = arena.wall_contacts[0]
    wall0 = arena.wall_steps[0]
    for t in range(p.test_steps):
        left, right = policy(reading)
        reading = body.step(left, right)
        reward += sc.reward(reading, thr)
        d = arena.light_distance(0)
        dist += d
        near_steps += d < near
        held += arena.holding[0] >= 0
        if t % 5 == 0:
            path.append([round(arena.x[0], 3), round(arena.y[0], 3)])
    d1 = arena.puck_light_distances()
    n = p.test_steps
    result = {
        "reward": reward / n,
        "near_light": near_steps / n,
        "light_distance": dist / n,
        "wall_contacts": arena.wall_contacts[0] - contacts0,
        "wall_time": (arena.wall_steps[0] - wall0) / n,
        "holding": held / n,
        "pucks_near_start": sum(d < near for d in d0),
        "pucks_near_end": sum(d < near for d in d1),
        "pucks_delivered": sum(d < near for d in d1) - sum(d < near for d in d0),
        "puck_push_away": float(np.mean([b - a for a, b in zip(d0, d1, strict=True)]))
        if d0
        else 0.0,
        "path": path,
        "pucks_start": pucks_start,
        "pucks_end": _pucks(arena),
    }
    if hasattr(policy, "switches"):
        result["switches"] = policy.switches
        result["antibodies_used"] = len(policy.used)
    return result


def _pucks(arena: Arena) -> list[list[float]]:
    return [[round(x, 3), round(y, 3)] for x, y in zip(arena.px, arena.py, strict=True)]
