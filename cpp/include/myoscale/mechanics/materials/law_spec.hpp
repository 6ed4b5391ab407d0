// A law's declaration (DESIGN.md: "parameter sets are data with units and a
// source"): its parameter table (core/parameters.hpp; the model name is the
// law's registry name, e.g. "guccione"), the named sets of SPEC.md §6.3 as sets
// of that table, and a builder. Each law declares all of it once, in its own
// .cpp next to its formulas; the registry (registry.hpp) lists the laws.
//
// A law with a flat parameter struct P declares a StructTable<P> and gets its
// spec from law_spec<Law>(): the builder fills defaults, checks names and
// ranges (one message format), and the law checks cross-parameter conditions
// (small-strain shear modulus > 0) in its constructor.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "myoscale/core/parameters.hpp"
#include "myoscale/mechanics/materials/material.hpp"

namespace myoscale::mechanics {

/// A law: its table, what it reads, and its builder.
struct LawSpec {
    const ParameterTable* table = nullptr;  ///< lives for the program
    bool uses_fibre = false;
    bool uses_activation = false;
    /// Build from (partial) values: defaults filled, names and ranges checked.
    std::function<std::shared_ptr<const Material>(const ParameterValues&)> build;

    const std::string& name() const { return table->model(); }
};

/// The spec of a law class Law with `static const StructTable<Law::Parameters>& parameter_table()`
/// and `static constexpr bool kUsesFibre, kUsesActivation`.
template <class Law>
LawSpec law_spec() {
    LawSpec s;
    s.table = &Law::parameter_table();
    s.uses_fibre = Law::kUsesFibre;
    s.uses_activation = Law::kUsesActivation;
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<Law>(Law::parameter_table().from_values(v));
    };
    return s;
}

/// The unit of stresses and moduli (SPEC.md §0).
inline const char* stress_unit() { return "N/cm^2"; }

}  // namespace myoscale::mechanics
