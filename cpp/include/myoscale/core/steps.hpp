// The step-count rule of SPEC.md §0, in one place: a run to T with step dt
// takes N = round(T/dt) steps (half away from zero, std::llround), t_n = n dt;
// an interval "on for 0 <= t < Ts" covers the steps n < round(Ts/dt).
// Every module (C++ and, through the binding, Python) counts steps here.
#pragma once

#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/types.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale {

/// The largest step count any run accepts (beyond it the time grid itself,
/// t_n = n dt, loses its last digits).
constexpr double kMaxStepCount = 9.0e15;

/// N = round(duration/dt) for duration >= 0 and dt > 0 (InputError naming
/// `what` otherwise, or when N does not fit).
inline Index step_count(double duration, double dt, const std::string& what = "t_end") {
    if (!(std::isfinite(duration) && duration >= 0.0))
        throw InputError(what + " must be finite and >= 0, got " + format_number(duration));
    if (!(std::isfinite(dt) && dt > 0.0)) throw InputError("dt must be finite and > 0, got " + format_number(dt));
    const double n = duration / dt;
    if (!(n < kMaxStepCount))
        throw InputError(what + "/dt = " + format_number(n) + " steps is more than any run can take (" +
                         format_number(kMaxStepCount) + "); use a larger dt or a shorter " + what);
    return static_cast<Index>(std::llround(n));
}

}  // namespace myoscale
