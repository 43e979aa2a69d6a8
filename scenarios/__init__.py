"""Tasks and bodies: the OR-gate task; the arena, its light and the S1, S2 and S3 scenarios;
the body contract with its simulated and NXT bodies and the emulated brick; the scripted
policies and the reward audit. Imports only the core and the agents."""
