// SPEC.md §6.3(b): Mooney–Rivlin law W̄ = C10(Ī1−3) + C01(Ī2−3) (§5.3.3 beam). μ = 2(C10 + C01) > 0.
#include "myoscale/mechanics/materials/mooney_rivlin.hpp"

namespace myoscale::mechanics {

namespace {
const char* kStress = "N/cm^2";
}

// --- (b) Mooney–Rivlin -------------------------------------------------------

MooneyRivlin::MooneyRivlin(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*(C10 + C01)", shear_modulus());
}

LawSpec MooneyRivlin::spec() {
    LawSpec s;
    s.name = "mooney_rivlin";
    s.description = "Mooney-Rivlin: C10(I1b-3) + C01(I2b-3) + (K/2)(J-1)^2";
    s.source = "SPEC.md 6.3(b); dissertation 5.3.3";
    const std::string src = "SPEC.md 6.3(b)";
    s.parameters = {required_parameter("C10", kStress, "I1 coefficient", src),
                    required_parameter("C01", kStress, "I2 coefficient (mu = 2(C10 + C01) > 0)", src),
                    bulk_modulus_parameter("SPEC.md 6.2")};
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<MooneyRivlin>(Parameters{v.at("C10"), v.at("C01"), v.at("K")});
    };
    return s;
}

ParameterValues MooneyRivlin::parameters() const { return {{"C10", p_.C10}, {"C01", p_.C01}, {"K", p_.K}}; }

IsochoricEnergy MooneyRivlin::isochoric(const Kinematics& k, double) const {
    PolynomialCoefficients c;
    c.C10 = p_.C10;
    c.C01 = p_.C01;
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

}  // namespace myoscale::mechanics
