"""Tasks and bodies: the OR-gate task (later: arena, S1/S2/S3, NXT body)."""
