"""SPEC.md studies built on the model modules (issue #11: studies live here, not in the models)."""
