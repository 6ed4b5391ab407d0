"""myoscale: multi-scale electro-chemical-mechanical simulation of skeletal muscle.

The numerics live in the C++ extension ``myoscale._core``; this package adds
validation with clear messages, defaults, I/O, plots and the command line.
Equations and verification cases are those of SPEC.md (section numbers are
quoted in each module's docstring).
"""
from ._core import __version__  # noqa: F401
from .errors import (  # noqa: F401
    Error,
    InputError,
    Interrupted,
    InvertedConfigurationError,
    MemoryBudgetError,
    NumericalError,
    SolverError,
    StabilityError,
)
from .parameters import Parameters  # noqa: F401
from .resources import available_memory, max_threads, memory_budget, set_memory_budget  # noqa: F401
from .signals import detect_crossings, first_crossing  # noqa: F401
from . import chemistry, crossbridge, excitation, motor_units  # noqa: F401,E402

__all__ = [
    "chemistry",
    "crossbridge",
    "excitation",
    "motor_units",
    "Error",
    "InputError",
    "Interrupted",
    "InvertedConfigurationError",
    "MemoryBudgetError",
    "NumericalError",
    "Parameters",
    "available_memory",
    "max_threads",
    "memory_budget",
    "set_memory_budget",
    "SolverError",
    "StabilityError",
    "detect_crossings",
    "first_crossing",
]
