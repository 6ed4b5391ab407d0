// SPEC.md §6.3(a): reduced polynomial / Yeoh law W̄ = C10(Ī1−3) + C20(Ī1−3)² + C30(Ī1−3)³
#include "myoscale/mechanics/materials/reduced_polynomial.hpp"

namespace myoscale::mechanics {

namespace {
const char* kStress = "N/cm^2";
}

// --- (a) reduced polynomial / Yeoh -------------------------------------------

ReducedPolynomial::ReducedPolynomial(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*C10", shear_modulus());
}

LawSpec ReducedPolynomial::spec() {
    LawSpec s;
    s.name = "reduced_polynomial";
    s.description = "Reduced polynomial (Yeoh): C10(I1b-3) + C20(I1b-3)^2 + C30(I1b-3)^3 + (K/2)(J-1)^2; "
                    "tendon and connective tissue sets";
    s.source = "SPEC.md 6.3(a); eq 6.7; Tables 3-2, 6-1";
    const std::string src = "SPEC.md 6.3(a)";
    s.parameters = {required_parameter("C10", kStress, "linear coefficient (mu = 2 C10 > 0)", src),
                    parameter_with_default("C20", kStress, "quadratic coefficient", src, 0.0),
                    parameter_with_default("C30", kStress, "cubic coefficient", src, 0.0),
                    bulk_modulus_parameter("SPEC.md 6.2")};
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<ReducedPolynomial>(Parameters{v.at("C10"), v.at("C20"), v.at("C30"), v.at("K")});
    };
    return s;
}

ParameterValues ReducedPolynomial::parameters() const {
    return {{"C10", p_.C10}, {"C20", p_.C20}, {"C30", p_.C30}, {"K", p_.K}};
}

IsochoricEnergy ReducedPolynomial::isochoric(const Kinematics& k, double) const {
    PolynomialCoefficients c;
    c.C10 = p_.C10;
    c.C20 = p_.C20;
    c.C30 = p_.C30;
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

}  // namespace myoscale::mechanics
