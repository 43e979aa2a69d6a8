"""A hill climber in place of the (1+1)-online ES: a fixed mutation step, and what it is given
(a neighbour's broadcast, an iPkt's controller) as its next challenger.

A learner plugin is a function (rng, task, *, social, params) -> learner; the learner has
`step()`, `es` (its `champion`, `fitness`, `solved`), `receive(weights)`,
`offer(weights, fitness)` and `evaluations`.
"""

import numpy as np

from tartarus_py.agents.es import OnlineES


class HillClimber:
    def __init__(self, es, evaluate, rng, step=0.5):
        self.es, self.evaluate, self.rng, self.step_size = es, evaluate, rng, step
        self.evaluations = 0
        self.next = None

    def receive(self, weights):
        self.next = weights

    def offer(self, weights, fitness):
        self.next = weights

    def step(self):
        self.evaluations += 1
        if self.next is not None:
            challenger, self.next = self.next, None
        else:
            noise = self.step_size * self.rng.standard_normal(len(self.es.champion))
            challenger = np.clip(self.es.champion + noise, -4.0, 4.0)
        fitness, solved = self.evaluate(challenger)
        if fitness > self.es.fitness:
            self.es.champion, self.es.fitness, self.es.solved = challenger, fitness, solved


def hill_climber(rng, task, *, social, params):
    w = rng.uniform(-params.init_range, params.init_range, task.n_weights)
    fitness, solved = task.evaluate(w)
    es = OnlineES(w, fitness, solved, 0.5, 0.5, 0.5, params.weight_bound)
    return HillClimber(es, task.evaluate, rng)
