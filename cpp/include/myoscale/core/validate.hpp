// Argument checks shared by every module, with uniform messages that name the
// parameter, the value and the valid range.
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale {

inline std::string format_number(double v) {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
}

/// Throw InputError unless value is finite.
inline void require_finite(const char* name, double value) {
    if (!std::isfinite(value))
        throw InputError(std::string(name) + " must be finite, got " + format_number(value));
}

/// Throw InputError unless value is finite and > 0.
inline void require_positive(const char* name, double value) {
    if (!(std::isfinite(value) && value > 0.0))
        throw InputError(std::string(name) + " must be finite and > 0, got " + format_number(value));
}

/// Throw InputError unless value is finite and >= 0.
inline void require_nonnegative(const char* name, double value) {
    if (!(std::isfinite(value) && value >= 0.0))
        throw InputError(std::string(name) + " must be finite and >= 0, got " + format_number(value));
}

/// Throw InputError unless n >= minimum.
inline void require_at_least(const char* name, Index n, Index minimum) {
    if (n < minimum)
        throw InputError(std::string(name) + " must be >= " + std::to_string(minimum) + ", got " +
                         std::to_string(n));
}

/// Throw InputError unless every entry of x is finite; the message names the first bad index.
template <class Derived>
void require_all_finite(const char* name, const Eigen::DenseBase<Derived>& x) {
    for (Index i = 0; i < x.size(); ++i) {
        const double v = x.derived().data()[i];
        if (!std::isfinite(v))
            throw InputError(std::string(name) + " has a non-finite entry at index " + std::to_string(i) +
                             " (" + format_number(v) + ")");
    }
}

}  // namespace myoscale
