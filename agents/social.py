"""Online learning with sharing: social learning for broadcast, encapsulated learning for IPM.

One evaluation per call of `step()` (docs/architecture.md, "Learners"): a re-evaluation of the
champion, a social step (challenger = the most recently received controller), or an
individual ES step. A controller offered by a visiting iPkt is the challenger of the first
evaluation that *starts* after it arrived (docs/interpretations.md, "Offer timing"):
evaluations take time, and the one under way when the iPkt arrives was already running with
another challenger.
Encapsulated learning is the same learner with p_social = 0 and no inbox. `Lineage` logs
where the champion came from while it solves the task (docs/interpretations.md, "Lineage and
the no-sharing control").
"""

from __future__ import annotations

import hashlib
from collections import deque
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from tartarus_py.agents.es import OnlineES

__all__ = ["KeepsLineage", "Learner", "Lineage", "fingerprint"]

Evaluate = Callable[[np.ndarray], tuple[float, bool]]  # weights -> (fitness, solves the task)


def fingerprint(weights: Any) -> str:
    """A controller's identity by content: the first 8 bytes of blake2b of its float64 bytes, in
    hex. Weights travel exactly, so a received controller keeps its sender's fingerprint."""
    raw = np.ascontiguousarray(weights, dtype=float).tobytes()
    return hashlib.blake2b(raw, digest_size=8).hexdigest()


class Lineage:
    """A node's solutions and where each came from: `[t, fingerprint, parent, via]` per change of
    a solving champion (fingerprint None: it holds no solution any more), at most `cap` records."""

    def __init__(self, es: OnlineES, cap: int = 4096) -> None:
        self.log: list[list[Any]] = []
        self.cap = cap
        self.dropped = 0  # records past the cap
        self.held = fingerprint(es.champion) if es.solved else None
        self._via: str | None = None  # how the champion changed in the evaluation just ended
        if self.held is not None:
            self._append([0.0, self.held, None, "own"])

    def changed(self, via: str) -> None:
        """The champion was replaced: by an own mutant ('own') or a received one ('shared')."""
        self._via = via

    def stamp(self, now: float, es: OnlineES) -> None:
        """After an evaluation that ended at `now`: log the change it made, if it concerns a
        solution (a solution replaced, found, or lost to a fitter non-solution)."""
        via, self._via = self._via, None
        if via is None:
            return
        fp = fingerprint(es.champion) if es.solved else None
        if fp is None and self.held is None:
            return
        self._append([round(now, 6), fp, self.held, via])
        self.held = fp

    def _append(self, record: list[Any]) -> None:
        if len(self.log) < self.cap:
            self.log.append(record)
        else:
            self.dropped += 1


@runtime_checkable
class KeepsLineage(Protocol):
    """A learner that logs where its solutions came from (`Learner` does; a learner plugin may
    not): the OR-gate nodes report its log for the lineage measures."""

    lineage: Lineage


class Learner:
    def __init__(
        self,
        es: OnlineES,
        evaluate: Evaluate,
        rng: np.random.Generator,
        *,
        p_reeval: float,
        p_social: float = 0.0,
        inbox_size: int = 20,
    ) -> None:
        self.es = es
        self.evaluate = evaluate
        self.rng = rng
        self.p_reeval = p_reeval
        self.p_social = p_social
        self.inbox: deque[np.ndarray] = deque(maxlen=inbox_size)
        self.offered: np.ndarray | None = None  # challenger of the evaluation under way
        self._pending: tuple[np.ndarray, float] | None = None  # offered during it, for the next
        self.evaluations = 0
        self.lineage = Lineage(es)

    def receive(self, weights: np.ndarray) -> None:
        """A peer's controller arrives (broadcast); the oldest falls out of a full inbox."""
        self.inbox.append(weights)

    def offer(self, weights: np.ndarray, fitness: float) -> None:
        """An iPkt offers a controller for the next evaluation (the fitter of several offers)."""
        if self._pending is None or fitness > self._pending[1]:
            self._pending = (weights, fitness)

    def step(self) -> None:
        """One evaluation ends now."""
        try:
            self._evaluate_once()
        finally:
            self.offered = None if self._pending is None else self._pending[0]
            self._pending = None

    def _evaluate_once(self) -> None:
        self.evaluations += 1
        es = self.es
        if self.offered is not None:
            challenger, self.offered = self.offered, None
            fitness, solved = self.evaluate(challenger)
            if es.tell(challenger, fitness, solved, mutant=False):
                self.lineage.changed("shared")
            return
        r = self.rng.random()
        if r < self.p_reeval:
            es.reevaluated(self.evaluate(es.champion)[0])
        elif r < self.p_reeval + self.p_social and self.inbox:
            challenger = self.inbox.pop()
            fitness, solved = self.evaluate(challenger)
            if es.tell(challenger, fitness, solved, mutant=False):
                self.lineage.changed("shared")
        else:
            challenger = es.mutant(self.rng)
            fitness, solved = self.evaluate(challenger)
            if es.tell(challenger, fitness, solved, mutant=True):
                self.lineage.changed("own")
