"""Backends drive an experiment's sans-I/O nodes (docs/architecture.md, "Backends").

A backend receives an experiment (`tartarus_py.core.experiment.Experiment`: a node factory and
its plan) and never imports one. It owns the clock and the links; the interpreter
(`tartarus_py.core.interpreter`) does the rest. What a backend must do, whichever it is:

- build the nodes it drives from the run's seed streams (`tartarus_py.core.seeds`), and the
  topology schedule from the plan;
- call `on_start(now)` once, `on_iteration(now)` at the end of each iteration (1 ± jitter
  iterations apart) and `on_done(now)` after the last one;
- implement the interpreter's `Port`: its clock, each node's links in the current topology
  epoch, putting frames on the links (delivered to the neighbours of the epoch they were sent
  in), timers;
- quiesce at the end (no new iterations or sends; what is in flight is still delivered and
  counted) and return a `tartarus_py.core.record.RunRecord`.

`sim` (SimBackend) runs every node in one process in simpy virtual time, deterministically;
`zenoh` (zenoh/launcher.py's ZenohLauncher) runs every node as an OS process over Eclipse
Zenoh.
"""
