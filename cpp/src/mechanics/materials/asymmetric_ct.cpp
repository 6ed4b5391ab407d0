// Tension/compression-asymmetric connective tissue, SPEC.md §6.3(e), eq 6.8.
#include "myoscale/mechanics/materials/asymmetric_ct.hpp"

#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

AsymmetricConnectiveTissue::AsymmetricConnectiveTissue(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*A10_1 (compression side)", 2.0 * p.A10_1);
    require_positive_shear_modulus(law(), "2*(A10_1 + A10_2) (fibre tension side)", 2.0 * (p.A10_1 + p.A10_2));
}

LawSpec AsymmetricConnectiveTissue::spec() {
    LawSpec s;
    s.name = "asymmetric_ct";
    s.description = "Tension/compression-asymmetric CT: W1 + H(I4 - 1) W2, both A10(I1b-3) + A20(I1b-3)^2 + "
                    "A30(I1b-3)^3, I4 non-reduced, H(0) = 0; (K/2)(J-1)^2 in W1";
    s.source = "SPEC.md 6.3(e); eq 6.8";
    s.uses_fibre = true;
    const char* st = "N/cm^2";
    const std::string src = "SPEC.md 6.3(e)";
    s.parameters = {required_parameter("A10_1", st, "W1 linear coefficient (always on)", src),
                    parameter_with_default("A20_1", st, "W1 quadratic coefficient", src, 0.0),
                    parameter_with_default("A30_1", st, "W1 cubic coefficient", src, 0.0),
                    required_parameter("A10_2", st, "W2 linear coefficient (on when I4 > 1)", src),
                    parameter_with_default("A20_2", st, "W2 quadratic coefficient", src, 0.0),
                    parameter_with_default("A30_2", st, "W2 cubic coefficient", src, 0.0),
                    bounded_below(required_parameter("K", st, "bulk modulus of U = (K/2)(J - 1)^2 (in W1)", src),
                                  0.0, true)};
    s.build = [](const ParameterValues& v) -> std::shared_ptr<const Material> {
        return std::make_shared<AsymmetricConnectiveTissue>(Parameters{v.at("A10_1"), v.at("A20_1"), v.at("A30_1"),
                                                                       v.at("A10_2"), v.at("A20_2"), v.at("A30_2"),
                                                                       v.at("K")});
    };
    return s;
}

ParameterValues AsymmetricConnectiveTissue::parameters() const {
    return {{"A10_1", p_.A10_1}, {"A20_1", p_.A20_1}, {"A30_1", p_.A30_1}, {"A10_2", p_.A10_2},
            {"A20_2", p_.A20_2}, {"A30_2", p_.A30_2}, {"K", p_.K}};
}

IsochoricEnergy AsymmetricConnectiveTissue::isochoric(const Kinematics& k, double) const {
    const bool tension = k.I4 > 1.0;  // H(I4 - 1), H(0) = 0, at the current iterate
    PolynomialCoefficients c;
    c.C10 = p_.A10_1 + (tension ? p_.A10_2 : 0.0);
    c.C20 = p_.A20_1 + (tension ? p_.A20_2 : 0.0);
    c.C30 = p_.A30_1 + (tension ? p_.A30_2 : 0.0);
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

}  // namespace myoscale::mechanics
