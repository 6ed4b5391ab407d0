// Typed exceptions of the C++ core (DESIGN.md "Errors").
//
// Every message names the offending input and, where there is one, the fix.
// The pybind11 module maps each type to a Python exception of the same name
// (myoscale.InputError is a ValueError, NumericalError an ArithmeticError,
// SolverError a RuntimeError), so Python callers can catch them by type.
#pragma once

#include <stdexcept>
#include <string>

namespace myoscale {

/// Base of every error the core throws on purpose.
struct Error : std::runtime_error {
    using std::runtime_error::runtime_error;
};

/// An argument is out of its valid range, of the wrong shape, or non-finite.
struct InputError : Error {
    using Error::Error;
};

/// An explicit scheme was asked to step above its stability bound.
struct StabilityError : InputError {
    using InputError::InputError;
};

/// A computed state turned non-finite (NaN/Inf) in a run that should stay finite.
struct NumericalError : Error {
    using Error::Error;
};

/// An iterative solver (fixed point, Newton, Krylov) did not converge.
struct SolverError : Error {
    using Error::Error;
};

/// A configuration became inverted (det F <= 0); a Newton loop can catch this
/// to cut its step.
struct InvertedConfigurationError : SolverError {
    using SolverError::SolverError;
};

}  // namespace myoscale
