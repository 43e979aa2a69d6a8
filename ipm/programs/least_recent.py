# Least-recently-visited migration (Minar et al.): never-visited first, then the neighbour whose
# last visit by this iPkt lies furthest back; ties at random.


def choose(visited, candidates, rng):
    last = {node: i for i, node in enumerate(visited)}
    oldest = min(last.get(c, -1) for c in candidates)
    return _pick([c for c in candidates if last.get(c, -1) == oldest], rng)
