"""The OR-gate sharing experiment (`tartarus emulate`): nodes, the node factory, its runs."""
