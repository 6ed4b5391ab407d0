// SPEC.md §6.3(c): quadratic muscle matrix W̄ = Σ_{1≤i+j≤2} Cij (Ī1−3)^i (Ī2−3)^j (eq 3.54),
#include "myoscale/mechanics/materials/muscle_matrix.hpp"

namespace myoscale::mechanics {

namespace {
const char* kStress = "N/cm^2";
}

// --- (c) quadratic muscle matrix ---------------------------------------------

MuscleMatrix::MuscleMatrix(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*(C10 + C01)", shear_modulus());
}

LawSpec MuscleMatrix::spec() {
    LawSpec s;
    s.name = "muscle_matrix";
    s.description = "Quadratic muscle matrix (passive, isotropic): sum_{1<=i+j<=2} Cij (I1b-3)^i (I2b-3)^j "
                    "+ (K/2)(J-1)^2";
    s.source = "SPEC.md 6.3(c); eq 3.54; Tables 3-1, 6-2";
    const std::string src = "SPEC.md 6.3(c)";
    s.parameters = {required_parameter("C10", kStress, "(I1b-3) coefficient", src),
                    required_parameter("C01", kStress, "(I2b-3) coefficient (mu = 2(C10 + C01) > 0)", src),
                    parameter_with_default("C20", kStress, "(I1b-3)^2 coefficient", src, 0.0),
                    parameter_with_default("C11", kStress, "(I1b-3)(I2b-3) coefficient", src, 0.0),
                    parameter_with_default("C02", kStress, "(I2b-3)^2 coefficient", src, 0.0),
                    bulk_modulus_parameter("SPEC.md 6.3(c) table of K")};
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<MuscleMatrix>(Parameters{
            {v.at("C10"), v.at("C01"), v.at("C20"), v.at("C11"), v.at("C02")}, v.at("K")});
    };
    return s;
}

ParameterValues MuscleMatrix::parameters() const {
    return {{"C10", p_.c.C10}, {"C01", p_.c.C01}, {"C20", p_.c.C20},
            {"C11", p_.c.C11}, {"C02", p_.c.C02}, {"K", p_.K}};
}

IsochoricEnergy MuscleMatrix::isochoric(const Kinematics& k, double) const {
    PolynomialCoefficients c;
    c.C10 = p_.c.C10;
    c.C01 = p_.c.C01;
    c.C20 = p_.c.C20;
    c.C11 = p_.c.C11;
    c.C02 = p_.c.C02;
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

}  // namespace myoscale::mechanics
