// Registry of the hyperelastic laws and of every named parameter set of
// SPEC.md §6.3, keyed by name. Each law's parameter table (core/parameters.hpp,
// model = law name) is registered, so myoscale.Parameters("<law>", set=...)
// works for it. Building a law checks, with the one message format of the
// tables, unknown names, missing required values and values outside the
// declared range; the law then checks cross-parameter conditions
// (small-strain shear modulus > 0).
//
// A new law: its header/source pair (with parameter_table() and its named
// sets) and ONE line in the list of registry.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "myoscale/mechanics/materials/law_spec.hpp"

namespace myoscale::mechanics {

/// All laws, in a fixed order (their tables registered on first use).
const std::vector<LawSpec>& material_laws();
/// The law of that name; InputError listing the known names otherwise.
const LawSpec& material_law(const std::string& name);
/// All named sets of every law (NamedSet::model is the law), in law order.
const std::vector<NamedSet>& named_parameter_sets();
const NamedSet& named_parameter_set(const std::string& name);

/// Build a law from its name and (partial) parameter values.
std::shared_ptr<const Material> make_material(const std::string& law, const ParameterValues& values);
/// Build a named set, optionally overriding some of its values.
std::shared_ptr<const Material> make_named_material(const std::string& set, const ParameterValues& overrides = {});

}  // namespace myoscale::mechanics
