"""Exception types of myoscale.

They are defined in the C++ core and raised from it unchanged; Python-side
validation raises the same types, so callers catch one hierarchy:

* ``Error`` (RuntimeError) -- base of everything below
* ``InputError`` (ValueError) -- a bad argument: shape, dtype, range, non-finite
* ``StabilityError`` (InputError) -- an explicit step above its stability bound
* ``NumericalError`` (ArithmeticError) -- a state turned non-finite
* ``SolverError`` (RuntimeError) -- an iteration did not converge
* ``InvertedConfigurationError`` (SolverError) -- det F <= 0
"""
from ._core import (  # noqa: F401
    Error,
    InputError,
    InvertedConfigurationError,
    NumericalError,
    SolverError,
    StabilityError,
)
