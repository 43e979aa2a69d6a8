"""`tartarus study`: a protocol fixed before any run, its runs, and its claims tested
(docs/study.md)."""
