"""The zenoh backend (docs/zenoh.md): every node a process, every message a real publication.

`keys` builds every key expression, `session` opens sessions, `control` holds the control
plane's messages; a node process is `process` (its arguments and entry point) running
`node`, with its `links` (epochs and inboxes) and `join` (asking the controller for the spec
and, from elsewhere, for an id); `run` is one
run's controller, `launcher` the session and process factory for a set of runs, `warm` the
forkserver's warm-up.
"""
