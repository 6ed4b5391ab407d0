// Registry of laws and named parameter sets (SPEC.md §6.3).
#include "myoscale/mechanics/materials/registry.hpp"

// The list of laws: ONE line per law. X(name) refers to `LawSpec name_law()`,
// defined next to the law in materials/<name>.cpp (return law_spec<Law>();).
#define MYOSCALE_MATERIAL_LAWS(X) \
    X(reduced_polynomial)         \
    X(mooney_rivlin)              \
    X(muscle_matrix)              \
    X(blemker_muscle)             \
    X(asymmetric_ct)              \
    X(guccione)                   \
    X(neo_hookean)

namespace myoscale::mechanics {

#define MYOSCALE_DECLARE_LAW(name) LawSpec name##_law();
MYOSCALE_MATERIAL_LAWS(MYOSCALE_DECLARE_LAW)
#undef MYOSCALE_DECLARE_LAW

namespace {

std::vector<LawSpec> build_laws() {
#define MYOSCALE_LAW_ENTRY(name) name##_law(),
    std::vector<LawSpec> laws = {MYOSCALE_MATERIAL_LAWS(MYOSCALE_LAW_ENTRY)};
#undef MYOSCALE_LAW_ENTRY
    for (const auto& l : laws) register_parameter_table(l.table);
    return laws;
}

template <class Item, class Name>
std::string names_of(const std::vector<Item>& items, Name name) {
    std::string s;
    for (const auto& it : items) s += (s.empty() ? "" : ", ") + name(it);
    return s;
}

std::vector<NamedSet> collect_sets() {
    std::vector<NamedSet> sets;
    for (const auto& l : material_laws())
        for (const auto& s : l.table->sets()) {
            for (const auto& other : sets)
                if (other.name == s.name)
                    throw InputError("material parameter set '" + s.name + "' is declared by both " + other.model +
                                     " and " + s.model);
            sets.push_back(s);
        }
    return sets;
}

}  // namespace

const std::vector<LawSpec>& material_laws() {
    static const std::vector<LawSpec> laws = build_laws();
    return laws;
}

const LawSpec& material_law(const std::string& name) {
    for (const auto& l : material_laws())
        if (l.name() == name) return l;
    throw InputError("unknown material law '" + name + "'; known laws: " +
                     names_of(material_laws(), [](const LawSpec& l) { return l.name(); }));
}

const std::vector<NamedSet>& named_parameter_sets() {
    static const std::vector<NamedSet> sets = collect_sets();
    return sets;
}

const NamedSet& named_parameter_set(const std::string& name) {
    for (const auto& s : named_parameter_sets())
        if (s.name == name) return s;
    throw InputError("unknown material parameter set '" + name + "'; known sets: " +
                     names_of(named_parameter_sets(), [](const NamedSet& s) { return s.name; }));
}

std::shared_ptr<const Material> make_material(const std::string& law, const ParameterValues& values) {
    return material_law(law).build(values);
}

std::shared_ptr<const Material> make_named_material(const std::string& set, const ParameterValues& overrides) {
    const NamedSet& s = named_parameter_set(set);
    ParameterValues v = s.values;
    for (const auto& kv : overrides) v[kv.first] = kv.second;
    return make_material(s.model, v);
}

}  // namespace myoscale::mechanics
