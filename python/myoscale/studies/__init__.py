"""SPEC.md studies built on the model modules (issue #11: studies live here, not in the models).

One module per area: :mod:`.calcium`, ...
"""

__all__: list = []  # the submodules are imported by name
