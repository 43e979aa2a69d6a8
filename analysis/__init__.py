"""Results: the runs.jsonl store, metrics, statistics and figures. Reads results files only."""
