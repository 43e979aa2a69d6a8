"""Intelligent packets: iPkt schema, migration programs, trusted program registry (DESIGN.md §7)."""
