// SPEC.md §6.3(a): reduced polynomial / Yeoh law W̄ = C10(Ī1−3) + C20(Ī1−3)² + C30(Ī1−3)³
#include "myoscale/mechanics/materials/reduced_polynomial.hpp"

namespace myoscale::mechanics {

const StructTable<ReducedPolynomial::Parameters>& ReducedPolynomial::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const char* st = stress_unit();
        const std::string src = "SPEC.md 6.3(a)";
        const std::string sets = "the named sets tendon, ct_soft, ct_medium, ct_stiff, ct_eq67, rubber_5_3";
        auto yeoh = [](double c10, double c20, double c30, double K) {
            return ParameterValues{{"C10", c10}, {"C20", c20}, {"C30", c30}, {"K", K}};
        };
        StructTable<Parameters> t("reduced_polynomial",
                                  "Reduced polynomial (Yeoh): C10(I1b-3) + C20(I1b-3)^2 + C30(I1b-3)^3 + "
                                  "(K/2)(J-1)^2; tendon and connective tissue sets",
                                  "SPEC.md 6.3(a); eq 6.7; Tables 3-2, 6-1");
        t.add_required(&Parameters::C10, "C10", st, "linear coefficient (mu = 2 C10 > 0)", src, any_finite(), sets)
            .add(&Parameters::C20, "C20", st, "quadratic coefficient", src)
            .add(&Parameters::C30, "C30", st, "cubic coefficient", src)
            .add_required(&Parameters::K, "K", st, "bulk modulus of U = (K/2)(J - 1)^2", "SPEC.md 6.2",
                          greater_than(0.0), sets)
            .with_set("tendon", "cubic tendon", "Table 3-2; SPEC.md 6.3(a)", yeoh(30, 80, 800, 5e5))
            .with_set("ct_soft", "connective tissue, soft", "Table 6-1; SPEC.md 6.3(a)", yeoh(7.5, 20, 200, 1.25e4))
            .with_set("ct_medium", "connective tissue, medium", "Table 6-1; SPEC.md 6.3(a)",
                      yeoh(15, 40, 400, 2.5e4))
            .with_set("ct_stiff", "connective tissue, stiff", "Table 6-1; SPEC.md 6.3(a)", yeoh(30, 80, 800, 5.0e4))
            .with_set("ct_eq67", "connective tissue of the RVE study", "eq 6.7; SPEC.md 6.3(a)",
                      yeoh(10, 20, 200, 1.0e3))
            .with_set("rubber_5_3", "carbon-black-filled rubber [R]: C20 < 0 taken from Yeoh's fit, K read as 1e3",
                      "dissertation 5.3; SPEC.md 6.3(a)", yeoh(0.373, -0.031, 0.005, 1.0e3));
        return t;
    }();
    return table;
}

ReducedPolynomial::ReducedPolynomial(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*C10", shear_modulus());
}

IsochoricEnergy ReducedPolynomial::isochoric(const Kinematics& k, double) const {
    PolynomialCoefficients c;
    c.C10 = p_.C10;
    c.C20 = p_.C20;
    c.C30 = p_.C30;
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

LawSpec reduced_polynomial_law() { return law_spec<ReducedPolynomial>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
