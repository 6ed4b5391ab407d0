// Parameter declarations: range checks and shorthand constructors.
#include "myoscale/mechanics/materials/law_spec.hpp"

#include <cmath>

#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics {

namespace {
std::string bound_text(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return format_number(v);
}
}  // namespace

bool ParameterSpec::accepts(double v) const {
    if (!std::isfinite(v)) return false;
    const bool lo_ok = lower_inclusive ? v >= lower : v > lower;
    const bool hi_ok = upper_inclusive ? v <= upper : v < upper;
    return lo_ok && hi_ok;
}

std::string ParameterSpec::range_text() const {
    const bool lo_closed = lower_inclusive && std::isfinite(lower);
    const bool hi_closed = upper_inclusive && std::isfinite(upper);
    return std::string(lo_closed ? "[" : "(") + bound_text(lower) + ", " + bound_text(upper) + (hi_closed ? "]" : ")");
}

ParameterSpec required_parameter(std::string name, std::string unit, std::string description, std::string source) {
    ParameterSpec p;
    p.name = std::move(name);
    p.unit = std::move(unit);
    p.description = std::move(description);
    p.source = std::move(source);
    return p;
}

ParameterSpec parameter_with_default(std::string name, std::string unit, std::string description,
                                     std::string source, double default_value) {
    ParameterSpec p = required_parameter(std::move(name), std::move(unit), std::move(description), std::move(source));
    p.default_value = default_value;
    return p;
}

ParameterSpec bounded_below(ParameterSpec p, double lo, bool strict) {
    p.lower = lo;
    p.lower_inclusive = !strict;
    return p;
}

ParameterSpec bulk_modulus_parameter(std::string source) {
    return bounded_below(required_parameter("K", "N/cm^2", "bulk modulus of U = (K/2)(J - 1)^2", std::move(source)),
                         0.0, true);
}

}  // namespace myoscale::mechanics
