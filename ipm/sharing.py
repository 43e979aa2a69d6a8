"""What an iPkt exchanges with its host's learner (docs/architecture.md, "iPkts").

The host logic (`ipm.host`) is the same for both kinds of learner; these adapters say what a
payload is compared with, what an iPkt picks up, and what an offer does:

- `ChampionSharing` (social/encapsulated learner): the host's champion controller.
- `AntibodySharing` (immune learner): antibodies, region by region. The host's counterpart
  of a carried antibody is its highest-C antibody whose paratope lies within ε of the
  carried one; an antibody the host has no counterpart for is new to it and always offered.
  An offer goes into XRep, where Algorithm 1 may select it in the next iteration.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tartarus_py.agents.immune import EPITOPE_SIZE, N_WEIGHTS, SharedAntibody
from tartarus_py.ipm.ipkt import Payload

__all__ = ["AntibodySharing", "ChampionSharing"]


class ChampionSharing:
    def __init__(self, learner: Any) -> None:
        self.learner = learner

    def accepts(self, payload: Payload) -> bool:
        """A payload the host's learner can run: as many weights as its champion."""
        return len(payload.weights) == len(self.learner.es.champion)

    def host_fitness(self, payload: Payload) -> float:
        return self.learner.es.fitness

    def carried(self, payload: Payload | None = None) -> Payload:
        es = self.learner.es
        return Payload(weights=es.champion.tolist(), fitness=es.fitness)

    def offer(self, payload: Payload, src: int) -> None:
        self.learner.offer(np.asarray(payload.weights, dtype=float), payload.fitness)


class AntibodySharing:
    def __init__(self, learner: Any) -> None:
        self.learner = learner

    def accepts(self, payload: Payload) -> bool:
        """An antibody the host can hold: a paratope in epitope space, a robot controller."""
        return len(payload.paratope) == EPITOPE_SIZE and len(payload.weights) == N_WEIGHTS

    def _counterpart(self, payload: Payload | None):
        lrn = self.learner
        pool = [ab for ab in lrn.irep if ab.evaluated]
        if payload is not None:
            pool = [ab for ab in pool if math.dist(ab.paratope, payload.paratope) <= lrn.epsilon]
        return max(pool, key=lambda ab: ab.concentration, default=None)

    def host_fitness(self, payload: Payload) -> float:
        ab = self._counterpart(payload)
        return -math.inf if ab is None else ab.concentration

    def carried(self, payload: Payload | None = None) -> Payload | None:
        """The host's counterpart of `payload` (its best antibody if None); None if it has none."""
        ab = self._counterpart(payload)
        if ab is None:
            return None
        return Payload(
            weights=ab.es.champion.tolist(),
            fitness=ab.concentration,
            paratope=list(ab.paratope),
        )

    def offer(self, payload: Payload, src: int) -> None:
        self.learner.receive(
            [
                SharedAntibody(
                    tuple(payload.paratope),
                    np.asarray(payload.weights, dtype=float),
                    payload.fitness,
                    src,
                )
            ]
        )
