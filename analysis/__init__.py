"""Results and what readers make of them: the results store (runs.jsonl, trace files) and the
metrics the runtime computes rows with; statistics, measures, figures, the replay and the
live dashboard. Imports only the core and the agents (tests/test_layout.py)."""
