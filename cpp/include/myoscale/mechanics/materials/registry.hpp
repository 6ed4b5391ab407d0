// Registry of the hyperelastic laws and of every named parameter set of
// SPEC.md §6.3, keyed by name. Building a law checks, with messages naming
// the parameter, its unit and range: unknown names, missing required values,
// values outside the declared range; the law then checks cross-parameter
// conditions (small-strain shear modulus > 0).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "myoscale/mechanics/materials/law_spec.hpp"

namespace myoscale::mechanics {

/// A named parameter set: which law, the values (N/cm² etc.), the source.
struct NamedParameterSet {
    std::string name;
    std::string law;
    std::string description;
    std::string source;
    ParameterValues values;
};

/// All laws, in a fixed order.
const std::vector<LawSpec>& material_laws();
/// The law of that name; InputError listing the known names otherwise.
const LawSpec& material_law(const std::string& name);
/// All named sets of SPEC.md §6.3.
const std::vector<NamedParameterSet>& named_parameter_sets();
const NamedParameterSet& named_parameter_set(const std::string& name);

/// The complete value set (defaults filled in) after name and range checks.
ParameterValues resolve_parameters(const LawSpec& law, const ParameterValues& given);
/// Build a law from its name and parameter values.
std::shared_ptr<const Material> make_material(const std::string& law, const ParameterValues& values);
/// Build a named set, optionally overriding some of its values.
std::shared_ptr<const Material> make_named_material(const std::string& set, const ParameterValues& overrides = {});

}  // namespace myoscale::mechanics
