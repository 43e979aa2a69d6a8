# Random migration: any neighbour, uniformly (the baseline policy).


def choose(visited, candidates, rng):
    return _pick(candidates, rng)
