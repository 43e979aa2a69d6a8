"""Backends drive sans-I/O node logic: `sim` (simpy, virtual time) and, later, `zenoh`."""
