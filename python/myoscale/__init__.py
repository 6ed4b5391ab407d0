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
    InvertedConfigurationError,
    NumericalError,
    SolverError,
    StabilityError,
)
from .signals import detect_crossings, first_crossing  # noqa: F401
from . import chemistry, crossbridge, excitation, motor_units  # noqa: F401,E402

__all__ = [
    "chemistry",
    "crossbridge",
    "excitation",
    "motor_units",
    "Error",
    "InputError",
    "InvertedConfigurationError",
    "NumericalError",
    "SolverError",
    "StabilityError",
    "detect_crossings",
    "first_crossing",
]
