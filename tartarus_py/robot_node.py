"""One learning robot as a process (`tartarus node --body ...`): the immune learner on a body,
its own log and results, and with --connect antibody sharing with a swarm over zenoh.

The robot is the same `RobotNode` the sim backend drives (tartarus_py/robot.py); here a small
driver runs it in wall-clock time: messages that arrived during an iteration are handed to it
before the next one, its actions go out as codec frames on the swarm's keys (every robot hears
every robot: the paper's robots shared one Wi-Fi), timers fire between iterations. Learning
never waits for the network: if the router goes away, puts are dropped and the robot keeps
learning; zenoh's client reconnects when the router is back and sharing resumes.
Results: OUT/events.jsonl (a line per iteration, flushed as it happens) and OUT/result.json.
"""

from __future__ import annotations

import dataclasses
import heapq
import json
import os
import queue
import signal
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tartarus_py.codec import Codec, Rejected
from tartarus_py.config import LearnParams, ZenohSettings
from tartarus_py.events import Broadcast, Schedule, Send
from tartarus_py.ipm.host import IPktHost
from tartarus_py.ipm.registry import ProgramRegistry
from tartarus_py.ipm.sharing import AntibodySharing
from tartarus_py.keys import Keys
from tartarus_py.learn import _learner, arena_config
from tartarus_py.robot import RobotNode, Trainer
from tartarus_py.scenarios.arena import Arena, ArenaConfig, SimBody
from tartarus_py.scenarios.tasks import SCENARIOS, LightSchedule

__all__ = ["RobotArgs", "main", "run_robot"]


@dataclass(frozen=True)
class RobotArgs:
    """What a robot process needs. `body`: 'nxt' (a brick over nxt-python at `device`, or
    found over USB/Bluetooth) or 'sim' (an arena of its own)."""

    params: LearnParams  # resolved (scenario defaults filled in)
    out: str
    robot: int = 0
    body: str = "nxt"
    device: str = ""
    period: float = 0.1  # control period, seconds
    seed: int = 0
    swarm: str = "swarm"
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)
    key: bytes | None = None


class _Link:
    """The robot's zenoh side: frames out on its tx/rx keys, frames in onto a queue."""

    def __init__(self, a: RobotArgs) -> None:
        from tartarus_py.zsession import _insert, client_config, direct, open_session

        z = a.zenoh
        conf = client_config(z, z.connect, user=z.user, password=z.password)
        # Keep trying to reach the router, quickly, while it is away (zenoh re-declares
        # subscriptions on reconnection by itself).
        _insert(
            conf,
            "connect/retry",
            {"period_init_ms": 200, "period_max_ms": 2000, "period_increase_factor": 2},
        )
        self.session = open_session(conf, joining=z.connect)
        self.me = a.robot
        self.keys = Keys(a.swarm)
        self.codec = Codec(a.key)
        self.q: queue.SimpleQueue = queue.SimpleQueue()
        put = self.q.put
        self.subs = [
            self.session.declare_subscriber(
                self.keys.tx_all, direct(lambda s: put(s.payload.to_bytes()))
            ),
            self.session.declare_subscriber(
                self.keys.rx(self.me), direct(lambda s: put(s.payload.to_bytes()))
            ),
        ]
        self.sent = Counter()
        self.rejected: Counter[str] = Counter()

    def incoming(self) -> list[tuple[int, Any]]:
        out = []
        while True:
            try:
                frame = self.q.get_nowait()
            except queue.Empty:
                return out
            try:
                env = self.codec.decode(frame)
            except Rejected as exc:
                self.rejected[exc.reason] += 1
                continue
            if env.src != self.me:
                out.append((env.src, env.msg))

    def broadcast(self, msg: Any) -> None:
        self._put(self.keys.tx(self.me), msg)

    def send(self, dst: int, msg: Any) -> None:
        self._put(self.keys.rx(dst), msg)

    def _put(self, key: str, msg: Any) -> None:
        try:
            self.session.put(key, self.codec.encode(self.me, msg, 0))
            self.sent[type(msg).__name__] += 1
        except Exception:  # noqa: BLE001 - no router: the robot learns on regardless
            self.sent["dropped"] += 1

    def close(self) -> None:
        for s in self.subs:
            try:
                s.undeclare()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        self.session.close()


def _body(a: RobotArgs) -> Any:
    if a.body == "nxt":
        from tartarus_py.scenarios.nxt_body import NxtBody

        return NxtBody.connect(a.device or None, period=a.period)
    return _Paced(SimBody(Arena(arena_config(SCENARIOS[a.params.scenario]))), a.period)


class _Paced:
    """A simulated body held to the control period in wall-clock time, as a robot is, so that
    robot processes on one machine iterate at a robot's pace and can hear each other."""

    def __init__(self, body: SimBody, period: float) -> None:
        self.body, self.period = body, period
        self._last = time.monotonic()

    def reset(self, seed: int | None = None) -> Any:
        self._last = time.monotonic()
        return self.body.reset(seed)

    def step(self, left: float, right: float) -> Any:
        wait = self._last + self.period - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        self._last = time.monotonic()
        return self.body.step(left, right)

    def stop(self) -> None:
        self.body.stop()

    def close(self) -> None:
        self.body.close()

    def __enter__(self) -> _Paced:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_robot(a: RobotArgs) -> dict[str, Any]:
    """Train (and test) one robot; write OUT/events.jsonl and OUT/result.json."""
    p, sc = a.params, SCENARIOS[a.params.scenario]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    learner_ss, host_ss = np.random.SeedSequence([a.seed, a.robot]).spawn(2)
    learner = _learner(p, np.random.default_rng(learner_ss), a.robot)
    # The b_light threshold of the paper's 2 m arena (a real arena's is the same by design).
    threshold = Arena(ArenaConfig()).light_threshold()
    link = _Link(a) if a.zenoh.connect else None
    t0 = time.time()
    with _body(a) as body:
        trainer = Trainer(body, learner, sc, LightSchedule(kind=p.light), threshold)
        host = None
        if link is not None and p.sharing == "ipkt":
            host = IPktHost(
                a.robot,
                learner,
                ProgramRegistry.builtin(),
                np.random.default_rng(host_ss),
                program_params={
                    "dwell": p.dwell,
                    "max_dwell": 10,
                    "trigger_fitness": p.share_concentration * sc.max_reward * p.tau,
                },
                hello_timeout=p.hello_timeout,
                sharing=AntibodySharing(learner),
            )
        node = RobotNode(
            a.robot,
            trainer,
            sharing=p.sharing if link else "none",
            share_c=p.share_concentration * sc.max_reward * p.tau,
            host=host,
            # iPkt k starts on robot k: the first --ipkts robots launch one each.
            ipkt_ids=(a.robot,) if host and a.robot < p.ipkts else (),
            policy=p.policy,
        )
        trainer.start(a.seed)
        timers: list[tuple[float, int, Any]] = []
        seq = 0
        it_s = (p.tau + p.recovery) * a.period  # wall-clock length of a full iteration

        def dispatch(actions: list) -> None:
            nonlocal seq
            for act in actions:
                if type(act) is Broadcast:
                    link.broadcast(act.msg)
                elif type(act) is Send:
                    link.send(act.dst, act.msg)
                elif type(act) is Schedule:
                    seq += 1
                    heapq.heappush(timers, (time.time() + act.delay * it_s, seq, act.event))

        with open(out / "events.jsonl", "a", encoding="utf-8") as events:
            for _ in range(p.iterations):
                now = learner.iteration
                if link is not None:
                    for src, msg in link.incoming():
                        dispatch(node.on_message(now, src, msg))
                    while timers and timers[0][0] <= time.time():
                        dispatch(node.on_timer(now, heapq.heappop(timers)[2]))
                actions = node.on_iteration(now)
                rec = {
                    "robot": a.robot,
                    **learner.log[-1],
                    "t": round(time.time(), 3),
                    "received": learner.received,
                }
                events.write(json.dumps(rec) + "\n")
                events.flush()
                if link is not None:
                    dispatch(actions)
        test_reward = 0.0
        policy = learner.policy()
        reading = trainer.reading
        for _ in range(p.test_steps):
            left, right = policy(reading)
            reading = body.step(left, right)
            test_reward += sc.reward(reading, threshold)
    result = {
        "robot": a.robot,
        "swarm": a.swarm,
        "body": a.body,
        "seed": a.seed,
        **dataclasses.asdict(p),
        "antibodies": len(learner.irep),
        "repertoire": [
            {
                "id": ab.id,
                "paratope": [round(v, 4) for v in ab.paratope],
                "concentration": round(ab.concentration, 4),
                "origin": ab.origin,
            }
            for ab in learner.irep
        ],
        "curve": [rec["fitness"] for rec in learner.log],
        "received": learner.received,
        "sources": sorted(learner.sources),
        "adopted": getattr(learner, "adopted", 0),
        "sent": dict(link.sent) if link else {},
        "rejected": dict(link.rejected) if link else {},
        "faults": dict(getattr(body, "faults", {})),
        "test_reward": test_reward / max(1, p.test_steps),
        "wall_s": round(time.time() - t0, 3),
    }
    if link is not None:
        link.close()
    tmp = out / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=1))
    os.replace(tmp, out / "result.json")
    return result


def _terminate(signum: int, frame: Any) -> None:
    raise SystemExit(143)  # unwinds through the body's context manager: motors stop


def main(a: RobotArgs) -> int:
    """Process entry point: SIGTERM stops the motors on the way out; errors are one line."""
    from tartarus_py.scenarios.nxt_body import BrickError
    from tartarus_py.zsession import ZenohError

    signal.signal(signal.SIGTERM, _terminate)
    try:
        result = run_robot(a)
    except (BrickError, ZenohError) as exc:
        print(f"tartarus node: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"robot {a.robot}: {result['antibodies']} antibodies, {len(result['curve'])} iterations, "
        f"test reward per step {result['test_reward']:.2f}; results in {a.out}/"
    )
    return 0
