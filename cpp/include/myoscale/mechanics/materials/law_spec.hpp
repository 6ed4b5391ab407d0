// Parameter declarations of the laws (DESIGN.md: "parameter sets are data with
// units and a source"). Each law declares its parameters once, in its own
// .cpp next to its formulas; the registry (registry.hpp) collects them, fills
// defaults, checks names and ranges, and builds the law.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

/// One parameter of a law.
struct ParameterSpec {
    std::string name;         ///< e.g. "C10"
    std::string unit;         ///< e.g. "N/cm^2", "1"
    std::string description;  ///< what it is
    std::string source;       ///< SPEC.md / dissertation section or table
    double default_value = std::numeric_limits<double>::quiet_NaN();  ///< NaN: required, no default
    double lower = -std::numeric_limits<double>::infinity();
    double upper = std::numeric_limits<double>::infinity();
    bool lower_inclusive = true;
    bool upper_inclusive = true;

    bool has_default() const { return default_value == default_value; }
    /// Is v finite and inside [lower, upper] (with the stated inclusiveness)?
    bool accepts(double v) const;
    /// Human-readable range, e.g. "(0, inf)" or "[0, 1]".
    std::string range_text() const;
};

/// A law: its registry name, description, source, parameters and builder.
struct LawSpec {
    std::string name;
    std::string description;
    std::string source;
    bool uses_fibre = false;
    bool uses_activation = false;
    std::vector<ParameterSpec> parameters;
    /// Build from a complete, range-checked set of values (the law checks
    /// cross-parameter conditions such as μ > 0 itself).
    std::function<std::shared_ptr<const Material>(const ParameterValues&)> build;
};

// Shorthand constructors used by the law declarations.
ParameterSpec required_parameter(std::string name, std::string unit, std::string description, std::string source);
ParameterSpec parameter_with_default(std::string name, std::string unit, std::string description,
                                     std::string source, double default_value);
/// The required bulk modulus K > 0 (N/cm²) of U = (K/2)(J − 1)², SPEC.md §6.2.
ParameterSpec bulk_modulus_parameter(std::string source);
/// Bounds: (lo, inf) if strict, [lo, inf) otherwise.
ParameterSpec bounded_below(ParameterSpec p, double lo, bool strict);

}  // namespace myoscale::mechanics
