// SPEC.md §6.3(b): Mooney–Rivlin law W̄ = C10(Ī1−3) + C01(Ī2−3) (§5.3.3 beam). μ = 2(C10 + C01) > 0.
#include "myoscale/mechanics/materials/mooney_rivlin.hpp"

namespace myoscale::mechanics {

const StructTable<MooneyRivlin::Parameters>& MooneyRivlin::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const char* st = stress_unit();
        const std::string src = "SPEC.md 6.3(b)", sets = "the named set mooney_rivlin_beam";
        StructTable<Parameters> t("mooney_rivlin", "Mooney-Rivlin: C10(I1b-3) + C01(I2b-3) + (K/2)(J-1)^2",
                                  "SPEC.md 6.3(b); dissertation 5.3.3");
        t.add_required(&Parameters::C10, "C10", st, "I1 coefficient", src, any_finite(), sets)
            .add_required(&Parameters::C01, "C01", st, "I2 coefficient (mu = 2(C10 + C01) > 0)", src, any_finite(),
                          sets)
            .add_required(&Parameters::K, "K", st, "bulk modulus of U = (K/2)(J - 1)^2", "SPEC.md 6.2",
                          greater_than(0.0), sets)
            .with_set("mooney_rivlin_beam", "beam of 5.3.3 (K as printed: nu ~ 0.0004)",
                      "dissertation 5.3.3; SPEC.md 6.3(b)", {{"C10", 10.0}, {"C01", 10.0}, {"K", 26.7}});
        return t;
    }();
    return table;
}

MooneyRivlin::MooneyRivlin(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*(C10 + C01)", shear_modulus());
}

IsochoricEnergy MooneyRivlin::isochoric(const Kinematics& k, double) const {
    PolynomialCoefficients c;
    c.C10 = p_.C10;
    c.C01 = p_.C01;
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

LawSpec mooney_rivlin_law() { return law_spec<MooneyRivlin>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
