"""Figures of the package (issue #11: numerics modules never import matplotlib).

One module per area: :mod:`.excitation`, :mod:`.crossbridge`, ...
"""

__all__: list = []  # the submodules are imported by name
