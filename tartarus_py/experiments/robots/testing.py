"""The testing phase of a trained robot (docs/immune.md, "Testing phase").

The best antibodies (or the single champion) run without evolution for `test_steps` control
steps from each of `test_episodes` fresh placements; in S3 with the light on and with it off.
On a simulated body the measures come from the arena's ground truth; a body without an arena
(an NXT, real or emulated) measures only what the robot senses itself (reward, holding), the
others are None, and the light is the room's (docs/interpretations.md, "Real and emulated NXT
robots"). Measures are means over the episodes; the path and pucks drawn are the first
episode's.
"""

from __future__ import annotations

from statistics import fmean
from typing import Any

from tartarus_py.config import LearnParams
from tartarus_py.scenarios.arena import Arena
from tartarus_py.scenarios.body import CS_PUCK, arena_of
from tartarus_py.scenarios.tasks import Scenario

__all__ = ["GROUND_TRUTH", "mean_measures", "test_phase"]

# Measures that need the arena's ground truth (None on a body without one).
GROUND_TRUTH = (
    "near_light",
    "light_distance",
    "wall_contacts",
    "wall_time",
    "pucks_near_start",
    "pucks_near_end",
    "pucks_delivered",
    "puck_push_away",
    "puck_light_end",
)


def test_phase(trainer: Any, seed: int, p: LearnParams, sc: Scenario) -> dict[str, Any]:
    """{condition: measures} of the trained robot (module docstring)."""
    conditions = {"on": True, "off": False} if sc.switching else {"on": True}
    out = {}
    by_hand = arena_of(trainer.body) is None and trainer.operator is not None
    lamp = trainer.light_log[-1] if trainer.light_log else True  # as training left it
    for j, (name, on) in enumerate(conditions.items()):
        eps = []
        for e in range(p.test_episodes):
            if by_hand:  # a real lamp and a real robot: a person sets them
                if on != lamp:
                    trainer.operator.lamp(on, trainer.learner.iteration)
                    lamp = on
                trainer.operator.place(name, e)
            eps.append(_test_once(trainer, seed + 1000 * j + e, p, sc, on))
        merged = dict(eps[0])
        for k, v in eps[0].items():
            if isinstance(v, list) or isinstance(v, bool):
                continue
            # None: not measured in that episode (no puck ever held, no arena)
            known = [ep[k] for ep in eps if ep.get(k) is not None]
            merged[k] = fmean(known) if known else None
        out[name] = merged
    return out


def mean_measures(tests: list[dict[str, Any]]) -> dict[str, Any]:
    """Per condition, the mean of each numeric measure over robots (those that have it)."""
    out: dict[str, Any] = {}
    for cond in tests[0]:
        out[cond] = {}
        for m, v in tests[0][cond].items():
            if isinstance(v, list) or isinstance(v, bool):
                continue
            vals = [t[cond][m] for t in tests if cond in t and t[cond].get(m) is not None]
            out[cond][m] = fmean(vals) if vals else None
    return out


def _test_once(trainer: Any, seed: int, p: LearnParams, sc: Scenario, on: bool) -> dict:
    sim = arena_of(trainer.body)
    if sim is None:
        return _sensed_only(trainer, seed, p, sc)
    arena = sim.arena
    body = trainer.body
    reading = body.reset(seed)
    arena.light_on = on
    policy = trainer.learner.policy()
    near = arena.cfg.near_light
    d0 = arena.puck_light_distances()
    pucks_start = _pucks(arena)
    thr = trainer.threshold
    reward = near_steps = held = dist = began = kept = 0.0
    terms: dict[str, float] = {}
    path = []
    contacts0 = arena.wall_contacts[0]
    wall0 = arena.wall_steps[0]
    for t in range(p.test_steps):
        left, right = policy(reading)
        was_holding = arena.holding[0] >= 0
        reading = body.step(left, right)
        step_terms = sc.terms(reading, thr)
        reward += sum(step_terms.values())
        for k, v in step_terms.items():
            terms[k] = terms.get(k, 0.0) + v
        d = arena.light_distance(0)
        dist += d
        near_steps += d < near
        held += arena.holding[0] >= 0
        began += was_holding
        kept += was_holding and arena.holding[0] >= 0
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
        # Of the steps that began with a puck in the gripper, the share that ended with it.
        "puck_retention": kept / began if began else None,
        "pucks_near_start": sum(d < near for d in d0),
        "pucks_near_end": sum(d < near for d in d1),
        "pucks_delivered": sum(d < near for d in d1) - sum(d < near for d in d0),
        "puck_push_away": fmean([b - a for a, b in zip(d0, d1, strict=True)]) if d0 else 0.0,
        "puck_light_end": fmean(d1) if d1 else None,
        **{f"term_{k}": v / n for k, v in terms.items()},
        "path": path,
        "pucks_start": pucks_start,
        "pucks_end": _pucks(arena),
    }
    _switches(policy, result)
    return result


def _sensed_only(trainer: Any, seed: int, p: LearnParams, sc: Scenario) -> dict:
    """The testing phase on a body without an arena: what the robot senses itself."""
    body = trainer.body
    reading = body.reset(seed)
    policy = trainer.learner.policy()
    reward = held = began = kept = 0.0
    terms: dict[str, float] = {}
    for _ in range(p.test_steps):
        left, right = policy(reading)
        was_holding = reading.cs == CS_PUCK
        reading = body.step(left, right)
        step_terms = sc.terms(reading, trainer.threshold)
        reward += sum(step_terms.values())
        for k, v in step_terms.items():
            terms[k] = terms.get(k, 0.0) + v
        held += reading.cs == CS_PUCK
        began += was_holding
        kept += was_holding and reading.cs == CS_PUCK
    n = p.test_steps
    result: dict[str, Any] = {
        "reward": reward / n,
        "holding": held / n,
        "puck_retention": kept / began if began else None,
        **{f"term_{k}": v / n for k, v in terms.items()},
    }
    result.update(dict.fromkeys(GROUND_TRUTH))
    result.update({"path": [], "pucks_start": [], "pucks_end": []})
    _switches(policy, result)
    return result


def _switches(policy: Any, result: dict[str, Any]) -> None:
    if hasattr(policy, "switches"):
        result["switches"] = policy.switches
        result["antibodies_used"] = len(policy.used)


def _pucks(arena: Arena) -> list[list[float]]:
    return [[round(x, 3), round(y, 3)] for x, y in zip(arena.px, arena.py, strict=True)]
