"""Mechanics: hyperelastic materials (SPEC.md §6), sparse linear solvers and the
total-Lagrangian RKPM/SCNI solver with penalty conditions, dead and follower loads and
Newton with load stepping (§8), quasi-static sequences with a changing activation field."""
from .materials import (  # noqa: F401
    LawInfo,
    Material,
    MaterialAssignment,
    MaterialResponse,
    NamedSet,
    ParameterSpec,
    law_info,
    list_laws,
    list_named_sets,
    make_material,
    named_sets,
)
from .solver import (  # noqa: F401
    HISTORY_COLUMNS,
    Dirichlet,
    MechanicsModel,
    NewtonOptions,
    Pressure,
    SequenceCheckpoint,
    SequenceResult,
    SolveResult,
    Spring,
    Traction,
    fixed,
    prescribed,
    roller,
)
from . import solver as _solver

__all__ = ["LawInfo", "Material", "MaterialAssignment", "MaterialResponse", "NamedSet", "ParameterSpec", "law_info",
           "list_laws", "list_named_sets", "make_material", "named_sets"] + _solver.__all__
