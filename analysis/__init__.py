"""What readers make of results: summaries and the claims' statistics, measures, figures, the
replay and the live dashboard. It reads through the results layer (`tartarus_py.results`) and
imports only that, the core and the agents (tests/test_layout.py)."""
