"""The oldest-first migration policy: an iPkt moves to the neighbour it left longest ago.

`source` is the program that travels inside every iPkt of a run that uses it: three functions
each host compiles once (tartarus' ipm/registry.py). `sha256` pins the source this package
was reviewed at: tartarus refuses to start a run if the two disagree.
"""

source = """
def exchange(carried_fitness, host_fitness):
    return "offer" if carried_fitness > host_fitness else "pickup"

def ready(dwell, carried_fitness, params):
    return dwell >= params["dwell"]

def choose(visited, candidates, rng):
    last = {node: i for i, node in enumerate(visited)}
    return min(sorted(candidates), key=lambda c: last.get(c, -1))
"""

sha256 = "784ccc0d1587e4607092b0ebe0a6c2ba4245150be5922907072c890a9149ba08"
