"""Mechanics: hyperelastic materials (SPEC.md §6) and, later, the RKPM/SCNI solver (§8)."""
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
