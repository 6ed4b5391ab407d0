// Registry of laws and named parameter sets (SPEC.md §6.3).
#include "myoscale/mechanics/materials/registry.hpp"

#include "myoscale/core/validate.hpp"
#include "myoscale/mechanics/materials/asymmetric_ct.hpp"
#include "myoscale/mechanics/materials/blemker_muscle.hpp"
#include "myoscale/mechanics/materials/guccione.hpp"
#include "myoscale/mechanics/materials/mooney_rivlin.hpp"
#include "myoscale/mechanics/materials/muscle_matrix.hpp"
#include "myoscale/mechanics/materials/reduced_polynomial.hpp"

namespace myoscale::mechanics {

namespace {

template <class Item>
std::string names_of(const std::vector<Item>& items) {
    std::string s;
    for (const auto& it : items) s += (s.empty() ? "" : ", ") + it.name;
    return s;
}

ParameterValues muscle_matrix_values(double K) {
    // Tables 3-1 and 6-2, SPEC.md §6.3(c).
    return {{"C10", 6.43}, {"C01", -3.80}, {"C20", 0.94}, {"C11", -0.43e-2}, {"C02", 0.5e-3}, {"K", K}};
}

ParameterValues with_blemker_defaults(ParameterValues v) {
    v["sigma_max"] = 30.0;
    v["lambda_ofl"] = 1.4;
    v["P1"] = 0.05;
    v["P2"] = 6.6;
    v["s_lin"] = 1.4;
    return v;
}

std::vector<NamedParameterSet> build_named_sets() {
    auto yeoh = [](double c10, double c20, double c30, double K) {
        return ParameterValues{{"C10", c10}, {"C20", c20}, {"C30", c30}, {"K", K}};
    };
    return {
        {"tendon", "reduced_polynomial", "cubic tendon", "Table 3-2; SPEC.md 6.3(a)", yeoh(30, 80, 800, 5e5)},
        {"ct_soft", "reduced_polynomial", "connective tissue, soft", "Table 6-1; SPEC.md 6.3(a)",
         yeoh(7.5, 20, 200, 1.25e4)},
        {"ct_medium", "reduced_polynomial", "connective tissue, medium", "Table 6-1; SPEC.md 6.3(a)",
         yeoh(15, 40, 400, 2.5e4)},
        {"ct_stiff", "reduced_polynomial", "connective tissue, stiff", "Table 6-1; SPEC.md 6.3(a)",
         yeoh(30, 80, 800, 5.0e4)},
        {"ct_eq67", "reduced_polynomial", "connective tissue of the RVE study", "eq 6.7; SPEC.md 6.3(a)",
         yeoh(10, 20, 200, 1.0e3)},
        {"rubber_5_3", "reduced_polynomial",
         "carbon-black-filled rubber [R]: C20 < 0 taken from Yeoh's fit, K read as 1e3",
         "dissertation 5.3; SPEC.md 6.3(a)", yeoh(0.373, -0.031, 0.005, 1.0e3)},
        {"mooney_rivlin_beam", "mooney_rivlin", "beam of 5.3.3 (K as printed: nu ~ 0.0004)",
         "dissertation 5.3.3; SPEC.md 6.3(b)", {{"C10", 10.0}, {"C01", 10.0}, {"K", 26.7}}},
        {"muscle_matrix_table3_1", "muscle_matrix", "passive muscle matrix, component scale (chapter 7)",
         "Table 3-1; SPEC.md 6.3(c)", muscle_matrix_values(5.0e3)},
        {"muscle_matrix_table6_2", "muscle_matrix", "passive muscle matrix of the 6.2 RVE", "Table 6-2; SPEC.md 6.3(c)",
         muscle_matrix_values(1.0e3)},
        {"muscle_matrix_sec6_3", "muscle_matrix", "passive muscle of 6.3 (HOM-1, HE-U: K = 500)",
         "SPEC.md 6.3(c), 6.4, 10", muscle_matrix_values(5.0e2)},
        {"blemker_muscle", "blemker_muscle", "active muscle: Table 3-1 matrix + Blemker fibre defaults",
         "Table 3-1; SPEC.md 6.3(c),(d)", with_blemker_defaults(muscle_matrix_values(5.0e3))},
        {"blemker_muscle_table6_2", "blemker_muscle", "active muscle of the 6.2 ageing study (Table 6-2 matrix)",
         "Table 6-2; SPEC.md 6.3(c),(d), 10", with_blemker_defaults(muscle_matrix_values(1.0e3))},
        {"asymmetric_ct", "asymmetric_ct", "tension/compression-asymmetric CT (W1 + H(I4-1) W2)",
         "eq 6.8; SPEC.md 6.3(e)",
         {{"A10_1", 4.0}, {"A20_1", 0.0}, {"A30_1", 0.0}, {"A10_2", 6.0}, {"A20_2", 20.0}, {"A30_2", 200.0},
          {"K", 1.0e3}}},
        {"guccione", "guccione", "Guccione benchmark set, converted from kPa (1 kPa = 0.1 N/cm^2)",
         "SPEC.md 6.3(f)", {{"C_g", 0.2}, {"b_f", 8.0}, {"b_t", 2.0}, {"b_fs", 4.0}, {"K", 100.0}}},
    };
}

}  // namespace

const std::vector<LawSpec>& material_laws() {
    static const std::vector<LawSpec> laws = {ReducedPolynomial::spec(), MooneyRivlin::spec(), MuscleMatrix::spec(),
                                              BlemkerMuscle::spec(), AsymmetricConnectiveTissue::spec(),
                                              Guccione::spec()};
    return laws;
}

const LawSpec& material_law(const std::string& name) {
    for (const auto& l : material_laws())
        if (l.name == name) return l;
    throw InputError("unknown material law '" + name + "'; known laws: " + names_of(material_laws()));
}

const std::vector<NamedParameterSet>& named_parameter_sets() {
    static const std::vector<NamedParameterSet> sets = build_named_sets();
    return sets;
}

const NamedParameterSet& named_parameter_set(const std::string& name) {
    for (const auto& s : named_parameter_sets())
        if (s.name == name) return s;
    throw InputError("unknown material parameter set '" + name + "'; known sets: " + names_of(named_parameter_sets()));
}

ParameterValues resolve_parameters(const LawSpec& law, const ParameterValues& given) {
    for (const auto& kv : given) {
        bool known = false;
        for (const auto& p : law.parameters) known = known || p.name == kv.first;
        if (!known)
            throw InputError("unknown parameter '" + kv.first + "' for material law '" + law.name +
                             "'; its parameters are: " + names_of(law.parameters));
    }
    ParameterValues out;
    std::string missing;
    for (const auto& p : law.parameters) {
        const auto it = given.find(p.name);
        if (it == given.end()) {
            if (p.has_default())
                out[p.name] = p.default_value;
            else
                missing += (missing.empty() ? "" : ", ") + p.name + " [" + p.unit + "]";
            continue;
        }
        if (!p.accepts(it->second))
            throw InputError("parameter " + p.name + " of material law '" + law.name + "' must be finite and in " +
                             p.range_text() + " " + p.unit + ", got " + format_number(it->second));
        out[p.name] = it->second;
    }
    if (!missing.empty())
        throw InputError("material law '" + law.name + "' is missing required parameter(s): " + missing);
    return out;
}

std::shared_ptr<const Material> make_material(const std::string& law, const ParameterValues& values) {
    const LawSpec& spec = material_law(law);
    return spec.build(resolve_parameters(spec, values));
}

std::shared_ptr<const Material> make_named_material(const std::string& set, const ParameterValues& overrides) {
    const NamedParameterSet& s = named_parameter_set(set);
    ParameterValues v = s.values;
    for (const auto& kv : overrides) v[kv.first] = kv.second;
    return make_material(s.law, v);
}

}  // namespace myoscale::mechanics
