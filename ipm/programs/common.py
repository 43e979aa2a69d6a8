# iPkt program, common part (docs: "iPkts"). Runs at each host; the policy part follows it and may
# redefine any function. Plain Python with no imports: a host compiles it once per digest.


def exchange(carried_fitness, host_fitness):
    """Offer the carried controller to a less fit host, else pick up the host's champion."""
    return "offer" if carried_fitness > host_fitness else "pickup"


def ready(dwell, carried_fitness, params):
    """Move after `dwell` host iterations."""
    return dwell >= params["dwell"]


def _pick(pool, rng):
    pool = sorted(pool)
    return pool[int(rng.integers(len(pool)))]
