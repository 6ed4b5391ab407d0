// Typed exceptions of the C++ core (DESIGN.md "Errors").
//
// Every message names the offending input and, where there is one, the fix.
// The pybind11 module maps each type to a Python exception of the same name,
// each a subclass of myoscale.Error and of the matching builtin
// (InputError a ValueError, MemoryBudgetError also a MemoryError,
// NumericalError an ArithmeticError, SolverError a RuntimeError, Interrupted
// a KeyboardInterrupt), so Python callers can catch them by either.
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

/// A size that needs more memory than the package-wide budget (core/memory.hpp);
/// the message quotes both.
struct MemoryBudgetError : InputError {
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

/// The user interrupted a long loop (SIGINT / Ctrl-C, core/interrupt.hpp).
struct Interrupted : Error {
    using Error::Error;
};

}  // namespace myoscale
