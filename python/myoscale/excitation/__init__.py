"""Excitation: FitzHugh-Nagumo and Hodgkin-Huxley cables (SPEC.md §1).

* :mod:`myoscale.excitation.fitzhugh_nagumo` -- FHN parameter sets S1-S3, rest
  state, frozen-recovery front, stability bounds, FTCS / predictor-corrector /
  BTCS-Newton cables, reaction-only phase-plane study (§1.3).
* :mod:`myoscale.excitation.hodgkin_huxley` -- the HH cable with backward Euler
  and the Mascagni fixed-point iteration on the gates (§1.2).
* :mod:`myoscale.excitation.cable_tree` -- FHN on branched neural trees, NMJ
  events at the endings, Monte-Carlo tree growth (§1.4, §2.1, §2.2).
* :mod:`myoscale.excitation.monodomain` -- 3D anisotropic FHN in tissue by the RK
  Galerkin method, fibre-aligned conductivity, forward Euler / IMEX (§1.5).
"""
from . import cable_tree, fitzhugh_nagumo, hodgkin_huxley, monodomain  # noqa: F401

__all__ = ["cable_tree", "fitzhugh_nagumo", "hodgkin_huxley", "monodomain"]
