"""The (1+1)-online evolution strategy of Bredeche et al. 2009 (docs/architecture.md,
"Learners")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OnlineES"]


@dataclass
class OnlineES:
    """Champion, its fitness, and the mutation step σ.

    A mutant that beats the champion replaces it and σ drops to σ_min (exploit around the new
    champion); a losing mutant doubles σ up to σ_max (explore). A foreign challenger (from a
    peer or an iPkt) that wins also resets σ to σ_min; one that loses leaves σ alone, since its
    failure says nothing about the step size (our reading; the paper does not say).
    """

    champion: np.ndarray
    fitness: float
    solved: bool
    sigma: float
    sigma_min: float
    sigma_max: float
    bound: float
    blend: bool = False

    def mutant(self, rng: np.random.Generator) -> np.ndarray:
        child = self.champion + self.sigma * rng.standard_normal(self.champion.shape[0])
        return np.clip(child, -self.bound, self.bound, out=child)

    def tell(self, challenger: np.ndarray, fitness: float, solved: bool, *, mutant: bool) -> bool:
        """Offer an evaluated challenger; True if it became the champion."""
        if fitness > self.fitness:
            self.champion, self.fitness, self.solved = challenger, fitness, solved
            self.sigma = self.sigma_min
            return True
        if mutant:
            self.sigma = min(2.0 * self.sigma, self.sigma_max)
        return False

    def reevaluated(self, fitness: float) -> None:
        """A re-evaluation of the champion: replace its fitness, or blend 0.8·old + 0.2·new."""
        self.fitness = 0.8 * self.fitness + 0.2 * fitness if self.blend else fitness
