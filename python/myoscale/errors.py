"""Exception types of myoscale.

They are defined in the C++ core (bindings/bind_core.cpp) and raised from it
unchanged; Python-side validation raises the same types, so callers catch one
hierarchy. Each is a subclass of ``myoscale.Error`` and of the matching builtin:

* ``Error`` (Exception) -- base of everything below
* ``InputError`` (Error, ValueError) -- a bad argument: shape, type, range, non-finite
* ``StabilityError`` (InputError) -- an explicit step above its stability bound
* ``MemoryBudgetError`` (InputError, MemoryError) -- a size above the memory budget
* ``NumericalError`` (Error, ArithmeticError) -- a state turned non-finite
* ``SolverError`` (Error, RuntimeError) -- an iteration did not converge
* ``InvertedConfigurationError`` (SolverError) -- det F <= 0

``Interrupted`` (KeyboardInterrupt, deliberately not an ``Error``, so that
``except myoscale.Error`` never swallows Ctrl-C) is raised when Ctrl-C stops a
long C++ loop; its ``result`` attribute holds the last complete state where
the run has one.
"""
from ._core import (  # noqa: F401
    Error,
    InputError,
    Interrupted,
    InvertedConfigurationError,
    MemoryBudgetError,
    NumericalError,
    SolverError,
    StabilityError,
)

__all__ = [
    "Error",
    "InputError",
    "Interrupted",
    "InvertedConfigurationError",
    "MemoryBudgetError",
    "NumericalError",
    "SolverError",
    "StabilityError",
]


def interrupted(message: str, result=None) -> Interrupted:
    """An Interrupted carrying the last complete state (raise it)."""
    e = Interrupted(message)
    e.result = result
    return e
