"""The zenoh backend (docs/zenoh.md): every node a process, every message a real publication.

`keys` builds every key expression, `session` opens sessions, `control` holds the control
plane's messages, `node` is a node process, `run` one run's controller, `launcher` the session
and process factory for a set of runs, `warm` the forkserver's warm-up.
"""
