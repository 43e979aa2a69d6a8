"""Learning robots (`tartarus learn`): the robot node, its bodies, the node factory, the
testing phase, its runs."""
