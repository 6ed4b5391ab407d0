"""Excitation: FitzHugh-Nagumo and Hodgkin-Huxley cables (SPEC.md §1)."""
