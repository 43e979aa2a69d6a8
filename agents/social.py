"""Online learning with sharing: social learning for broadcast, encapsulated learning for IPM.

One evaluation per call of `step()` (docs/architecture.md, "Learners"): a re-evaluation of the
champion, a social step (challenger = the most recently received controller), or an
individual ES step. A controller offered by a visiting iPkt is the challenger of the first
evaluation that *starts* after it arrived (docs/interpretations.md, "Offer timing"):
evaluations take time, and the one under way when the iPkt arrives was already running with
another challenger.
Encapsulated learning is the same learner with p_social = 0 and no inbox.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from tartarus_py.agents.es import OnlineES

__all__ = ["Learner"]

Evaluate = Callable[[np.ndarray], tuple[float, bool]]  # weights -> (fitness, solves the task)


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
            es.tell(challenger, fitness, solved, mutant=False)
            return
        r = self.rng.random()
        if r < self.p_reeval:
            es.reevaluated(self.evaluate(es.champion)[0])
        elif r < self.p_reeval + self.p_social and self.inbox:
            challenger = self.inbox.pop()
            fitness, solved = self.evaluate(challenger)
            es.tell(challenger, fitness, solved, mutant=False)
        else:
            challenger = es.mutant(self.rng)
            fitness, solved = self.evaluate(challenger)
            es.tell(challenger, fitness, solved, mutant=True)
