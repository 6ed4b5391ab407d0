"""Figures of the package (issue #11: numerics modules never import matplotlib)."""
