"""Example tartarus-py plugins (docs/extending.md, "A plugin package").

- `oldest_first`: an iPkt migration policy (entry point group `tartarus.policies`);
- `xor.XorGate`: a task in place of the OR gate (`tartarus.tasks`);
- `hill.hill_climber`: a learner in place of the (1+1)-ES (`tartarus.learners`);
- `point.point_robot`: a body for the learning robots (`tartarus.bodies`).
"""
