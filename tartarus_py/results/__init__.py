"""The results layer: what the runtime writes and reads back. The results store (runs.jsonl,
resuming, atomic files inside --out), trace files, the metrics rows are computed with, and the
variant a row belongs to. Imports only the core (tests/test_layout.py); the analysis readers
use (statistics, measures, figures, replay, dashboard) is `tartarus_py.analysis`, above it."""
