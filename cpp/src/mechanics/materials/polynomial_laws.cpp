// Isotropic polynomial laws, SPEC.md §6.3 (a)–(c).
#include "myoscale/mechanics/materials/polynomial_laws.hpp"

namespace myoscale::mechanics {

IsochoricEnergy polynomial_energy(const PolynomialCoefficients& c, double Ib1, double Ib2) {
    const double x = Ib1 - 3.0, y = Ib2 - 3.0;
    IsochoricEnergy w;
    w.W = c.C10 * x + c.C01 * y + c.C20 * x * x + c.C11 * x * y + c.C02 * y * y + c.C30 * x * x * x;
    w.d[0] = c.C10 + 2.0 * c.C20 * x + c.C11 * y + 3.0 * c.C30 * x * x;
    w.d[1] = c.C01 + c.C11 * x + 2.0 * c.C02 * y;
    w.dd[0][0] = 2.0 * c.C20 + 6.0 * c.C30 * x;
    w.dd[0][1] = w.dd[1][0] = c.C11;
    w.dd[1][1] = 2.0 * c.C02;
    return w;
}

namespace {
const char* kStress = "N/cm^2";
ParameterSpec bulk_modulus_spec(const std::string& source) {
    return bounded_below(required_parameter("K", kStress, "bulk modulus of U = (K/2)(J - 1)^2", source), 0.0, true);
}
}  // namespace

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
                    bulk_modulus_spec("SPEC.md 6.2")};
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
                    bulk_modulus_spec("SPEC.md 6.2")};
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
                    bulk_modulus_spec("SPEC.md 6.3(c) table of K")};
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
