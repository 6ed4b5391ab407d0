// Parameter tables: every model declares its parameters once, here in C++
// (DESIGN.md "Parameters"; in the spirit of FEBio's ADD_PARAMETER). A table
// lists, for each parameter, its name, unit, default (or "required" with the
// named sets that supply it), admissible range and source (SPEC.md section or
// reference). From the table come: validation with one message format
//   "<model>.<name> = <value> <unit> is outside <range>",
// the named parameter sets, the pybind11 binding of the parameter struct
// (bindings/struct_binding.hpp) and the Python `myoscale.Parameters` type.
//
// A model whose parameters are a plain struct of doubles declares a
// StructTable<S>, which also maps the struct's members to the names:
//
//   const StructTable<FhnParameters>& fhn_parameter_table() {
//       static const auto t = StructTable<FhnParameters>("fhn", "FitzHugh-Nagumo", "SPEC.md §1.3")
//           .add(&FhnParameters::c1, "c1", "1", "diffusion coefficient", "SPEC.md §1.3", at_least(0.0))
//           ...;
//       return t;
//   }
#pragma once

#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "myoscale/core/errors.hpp"

namespace myoscale {

using ParameterValues = std::map<std::string, double>;

/// Admissible range of a parameter: lower/upper bounds, each open or closed.
struct Range {
    double lower = -std::numeric_limits<double>::infinity();
    double upper = std::numeric_limits<double>::infinity();
    bool lower_inclusive = true;
    bool upper_inclusive = true;

    /// Is v finite and inside the range?
    bool contains(double v) const;
    /// e.g. "(0, inf)", "[0, 1]".
    std::string text() const;
};

Range any_finite();
Range greater_than(double lo);               ///< (lo, inf)
Range at_least(double lo);                   ///< [lo, inf)
Range closed(double lo, double hi);          ///< [lo, hi]
Range open_closed(double lo, double hi);     ///< (lo, hi]
Range closed_open(double lo, double hi);     ///< [lo, hi)
Range open(double lo, double hi);            ///< (lo, hi)

/// One parameter of a model.
struct ParameterSpec {
    std::string name;         ///< e.g. "C10"
    std::string unit;         ///< e.g. "N/cm^2"; "1" for dimensionless
    std::string description;  ///< what it is
    std::string source;       ///< SPEC.md / dissertation section or table
    double default_value = std::numeric_limits<double>::quiet_NaN();  ///< NaN: required
    std::string required_by;  ///< for a required parameter: the named sets that supply it
    Range range;

    bool has_default() const { return default_value == default_value; }
    bool accepts(double v) const { return range.contains(v); }
    std::string range_text() const { return range.text(); }
};

/// A named parameter set of a model (SPEC.md tables and sections).
struct NamedSet {
    std::string name;
    std::string model;  ///< table (model) the values belong to
    std::string description;
    std::string source;
    ParameterValues values;
};

/// The table of one model: its parameters and named sets.
class ParameterTable {
public:
    ParameterTable() = default;
    ParameterTable(std::string model, std::string description, std::string source);

    const std::string& model() const { return model_; }
    const std::string& description() const { return description_; }
    const std::string& source() const { return source_; }
    const std::vector<ParameterSpec>& parameters() const { return parameters_; }
    const std::vector<NamedSet>& sets() const { return sets_; }

    /// Append a parameter (names are unique; InputError on a default outside its range).
    ParameterTable& add_parameter(ParameterSpec p);
    /// Append a named set; its values are checked against the table (complete after defaults).
    ParameterTable& add_set(NamedSet s);

    /// The parameter of that name; InputError listing the names otherwise.
    const ParameterSpec& find(const std::string& name) const;
    bool has(const std::string& name) const;
    /// Throw InputError "<model>.<name> = <value> <unit> is outside <range>".
    void check(const ParameterSpec& p, double value) const;
    /// Complete, checked values: unknown names refused, defaults filled in,
    /// missing required parameters listed with their units, ranges checked.
    ParameterValues resolve(const ParameterValues& given) const;
    /// A named set's values (InputError listing the set names otherwise).
    const NamedSet& set(const std::string& name) const;
    /// Defaults of every parameter that has one.
    ParameterValues defaults() const;

    /// "name [unit]" of every parameter, comma separated (for messages).
    std::string names_text() const;

private:
    std::string model_, description_, source_;
    std::vector<ParameterSpec> parameters_;
    std::vector<NamedSet> sets_;
};

/// A table whose parameters are the double members of a struct S.
template <class S>
class StructTable : public ParameterTable {
public:
    using ParameterTable::ParameterTable;

    /// Declare member `m` as parameter `name`; its default is the member's
    /// value in a default-constructed S unless `required` is set.
    StructTable& add(double S::*m, std::string name, std::string unit, std::string description,
                     std::string source, Range range = any_finite()) {
        ParameterSpec p = spec(std::move(name), std::move(unit), std::move(description), std::move(source), range);
        p.default_value = S{}.*m;
        return declare(m, std::move(p));
    }
    /// Declare a required member (no default; `required_by` names the sets that supply it).
    StructTable& add_required(double S::*m, std::string name, std::string unit, std::string description,
                              std::string source, Range range, std::string required_by) {
        ParameterSpec p = spec(std::move(name), std::move(unit), std::move(description), std::move(source), range);
        p.required_by = std::move(required_by);
        return declare(m, std::move(p));
    }
    StructTable& with_set(std::string name, std::string description, std::string source, ParameterValues v) {
        add_set(NamedSet{std::move(name), model(), std::move(description), std::move(source), std::move(v)});
        return *this;
    }

    /// Range-check every member of s (one message format).
    void validate(const S& s) const {
        for (std::size_t i = 0; i < members_.size(); ++i) check(parameters()[i], s.*members_[i]);
    }
    ParameterValues to_values(const S& s) const {
        ParameterValues v;
        for (std::size_t i = 0; i < members_.size(); ++i) v[parameters()[i].name] = s.*members_[i];
        return v;
    }
    /// S from (partial) values: resolve() then assign.
    S from_values(const ParameterValues& given) const {
        const ParameterValues v = resolve(given);
        S s{};
        for (std::size_t i = 0; i < members_.size(); ++i) s.*members_[i] = v.at(parameters()[i].name);
        return s;
    }
    /// S of a named set.
    S from_set(const std::string& name) const { return from_values(set(name).values); }
    const std::vector<double S::*>& members() const { return members_; }

private:
    static ParameterSpec spec(std::string name, std::string unit, std::string description, std::string source,
                              Range range) {
        ParameterSpec p;
        p.name = std::move(name);
        p.unit = std::move(unit);
        p.description = std::move(description);
        p.source = std::move(source);
        p.range = range;
        return p;
    }
    StructTable& declare(double S::*m, ParameterSpec p) {
        add_parameter(std::move(p));
        members_.push_back(m);
        return *this;
    }
    std::vector<double S::*> members_;
};

// ----------------------------------------------------------- the registry

/// Register a table under its model name (done once by each model's table
/// function; InputError on a duplicate name). Tables live for the program.
void register_parameter_table(const ParameterTable* table);
/// Every registered table, in registration order.
const std::vector<const ParameterTable*>& parameter_tables();
/// The table of a model; InputError listing the models otherwise.
const ParameterTable& parameter_table(const std::string& model);

}  // namespace myoscale
