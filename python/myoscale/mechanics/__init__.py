"""Mechanics: hyperelastic materials (SPEC.md §6) and, later, the RKPM/SCNI solver (§8)."""
