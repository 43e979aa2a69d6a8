# Conscientious migration: the neighbour this iPkt has visited least often, never-visited first,
# ties at random (docs: "iPkts").


def choose(visited, candidates, rng):
    counts = {}
    for node in visited:
        counts[node] = counts.get(node, 0) + 1
    least = min(counts.get(c, 0) for c in candidates)
    return _pick([c for c in candidates if counts.get(c, 0) == least], rng)
