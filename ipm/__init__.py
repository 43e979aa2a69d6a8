"""Intelligent packets: iPkt schema, protocol messages, host, migration programs, trusted program
registry (docs/architecture.md, "iPkts")."""
