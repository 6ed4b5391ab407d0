// Parameter tables: ranges, resolution with one message format, the registry.
#include "myoscale/core/parameters.hpp"

#include <cmath>
#include <mutex>

#include "myoscale/core/validate.hpp"

namespace myoscale {

namespace {

std::string bound_text(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return format_number(v);
}

std::string value_with_unit(double v, const std::string& unit) {
    return format_number(v) + (unit.empty() || unit == "1" ? "" : " " + unit);
}

}  // namespace

bool Range::contains(double v) const {
    if (!std::isfinite(v)) return false;
    const bool lo_ok = lower_inclusive ? v >= lower : v > lower;
    const bool hi_ok = upper_inclusive ? v <= upper : v < upper;
    return lo_ok && hi_ok;
}

std::string Range::text() const {
    const bool lo_closed = lower_inclusive && std::isfinite(lower);
    const bool hi_closed = upper_inclusive && std::isfinite(upper);
    return std::string(lo_closed ? "[" : "(") + bound_text(lower) + ", " + bound_text(upper) + (hi_closed ? "]" : ")");
}

Range any_finite() { return Range{}; }
Range greater_than(double lo) { return Range{lo, std::numeric_limits<double>::infinity(), false, true}; }
Range at_least(double lo) { return Range{lo, std::numeric_limits<double>::infinity(), true, true}; }
Range closed(double lo, double hi) { return Range{lo, hi, true, true}; }
Range open_closed(double lo, double hi) { return Range{lo, hi, false, true}; }
Range closed_open(double lo, double hi) { return Range{lo, hi, true, false}; }
Range open(double lo, double hi) { return Range{lo, hi, false, false}; }

ParameterTable::ParameterTable(std::string model, std::string description, std::string source)
    : model_(std::move(model)), description_(std::move(description)), source_(std::move(source)) {}

ParameterTable& ParameterTable::add_parameter(ParameterSpec p) {
    if (has(p.name)) throw InputError(model_ + ": parameter '" + p.name + "' declared twice");
    if (p.has_default() && !p.accepts(p.default_value))
        throw InputError(model_ + "." + p.name + ": default " + value_with_unit(p.default_value, p.unit) +
                         " is outside " + p.range_text());
    parameters_.push_back(std::move(p));
    return *this;
}

ParameterTable& ParameterTable::add_set(NamedSet s) {
    for (const auto& other : sets_)
        if (other.name == s.name) throw InputError(model_ + ": named set '" + s.name + "' declared twice");
    s.model = model_;
    resolve(s.values);  // a set must pass its own table
    sets_.push_back(std::move(s));
    return *this;
}

bool ParameterTable::has(const std::string& name) const {
    for (const auto& p : parameters_)
        if (p.name == name) return true;
    return false;
}

const ParameterSpec& ParameterTable::find(const std::string& name) const {
    for (const auto& p : parameters_)
        if (p.name == name) return p;
    throw InputError("unknown parameter '" + name + "' of " + model_ + "; its parameters are: " + names_text());
}

std::string ParameterTable::names_text() const {
    std::string s;
    for (const auto& p : parameters_) s += (s.empty() ? "" : ", ") + p.name;
    return s;
}

void ParameterTable::check(const ParameterSpec& p, double value) const {
    if (!p.accepts(value))
        throw InputError(model_ + "." + p.name + " = " + value_with_unit(value, p.unit) + " is outside " +
                         p.range_text());
}

ParameterValues ParameterTable::resolve(const ParameterValues& given) const {
    for (const auto& kv : given) find(kv.first);  // unknown names refused
    ParameterValues out;
    std::string missing;
    for (const auto& p : parameters_) {
        const auto it = given.find(p.name);
        if (it == given.end()) {
            if (p.has_default())
                out[p.name] = p.default_value;
            else
                missing += (missing.empty() ? "" : ", ") + p.name + " [" + p.unit + "]";
            continue;
        }
        check(p, it->second);
        out[p.name] = it->second;
    }
    if (!missing.empty()) throw InputError(model_ + " is missing required parameter(s): " + missing);
    return out;
}

const NamedSet& ParameterTable::set(const std::string& name) const {
    for (const auto& s : sets_)
        if (s.name == name) return s;
    std::string names;
    for (const auto& s : sets_) names += (names.empty() ? "" : ", ") + s.name;
    throw InputError("unknown parameter set '" + name + "' of " + model_ +
                     (names.empty() ? std::string(" (it has no named sets)") : "; known sets: " + names));
}

ParameterValues ParameterTable::defaults() const {
    ParameterValues v;
    for (const auto& p : parameters_)
        if (p.has_default()) v[p.name] = p.default_value;
    return v;
}

// ---------------------------------------------------------------- registry

namespace {
std::mutex& registry_mutex() {
    static std::mutex m;
    return m;
}
std::vector<const ParameterTable*>& registry() {
    static std::vector<const ParameterTable*> r;
    return r;
}
}  // namespace

void register_parameter_table(const ParameterTable* table) {
    std::lock_guard<std::mutex> lock(registry_mutex());
    for (const auto* t : registry()) {
        if (t == table) return;
        if (t->model() == table->model())
            throw InputError("parameter table '" + table->model() + "' registered twice");
    }
    registry().push_back(table);
}

const std::vector<const ParameterTable*>& parameter_tables() { return registry(); }

const ParameterTable& parameter_table(const std::string& model) {
    std::lock_guard<std::mutex> lock(registry_mutex());
    std::string names;
    for (const auto* t : registry()) {
        if (t->model() == model) return *t;
        names += (names.empty() ? "" : ", ") + t->model();
    }
    throw InputError("unknown model '" + model + "'; models with parameter tables: " + names);
}

}  // namespace myoscale
