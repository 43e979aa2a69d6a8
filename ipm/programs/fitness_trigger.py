# Fitness-triggered variant: stay until the carried controller is good enough (or max_dwell
# host iterations have passed), then move conscientiously (the paper's "move ... when a
# controller with a desired fitness is found").


def ready(dwell, carried_fitness, params):
    if dwell < params["dwell"]:
        return False
    return carried_fitness >= params["trigger_fitness"] or dwell >= params["max_dwell"]
