// Tension/compression-asymmetric connective tissue, SPEC.md §6.3(e), eq 6.8.
#include "myoscale/mechanics/materials/asymmetric_ct.hpp"

#include "myoscale/mechanics/materials/polynomial.hpp"

namespace myoscale::mechanics {

AsymmetricConnectiveTissue::AsymmetricConnectiveTissue(const Parameters& p) : DecoupledMaterial(p.K), p_(p) {
    require_positive_shear_modulus(law(), "2*A10_1 (compression side)", 2.0 * p.A10_1);
    require_positive_shear_modulus(law(), "2*(A10_1 + A10_2) (fibre tension side)", 2.0 * (p.A10_1 + p.A10_2));
}

const StructTable<AsymmetricConnectiveTissue::Parameters>& AsymmetricConnectiveTissue::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const char* st = stress_unit();
        const std::string src = "SPEC.md 6.3(e)", sets = "the named set asymmetric_ct";
        StructTable<Parameters> t("asymmetric_ct",
                                  "Tension/compression-asymmetric CT: W1 + H(I4 - 1) W2, both A10(I1b-3) + "
                                  "A20(I1b-3)^2 + A30(I1b-3)^3, I4 non-reduced, H(0) = 0; (K/2)(J-1)^2 in W1",
                                  "SPEC.md 6.3(e); eq 6.8");
        t.add_required(&Parameters::A10_1, "A10_1", st, "W1 linear coefficient (always on)", src, any_finite(), sets)
            .add(&Parameters::A20_1, "A20_1", st, "W1 quadratic coefficient", src)
            .add(&Parameters::A30_1, "A30_1", st, "W1 cubic coefficient", src)
            .add_required(&Parameters::A10_2, "A10_2", st, "W2 linear coefficient (on when I4 > 1)", src,
                          any_finite(), sets)
            .add(&Parameters::A20_2, "A20_2", st, "W2 quadratic coefficient", src)
            .add(&Parameters::A30_2, "A30_2", st, "W2 cubic coefficient", src)
            .add_required(&Parameters::K, "K", st, "bulk modulus of U = (K/2)(J - 1)^2 (in W1)", src,
                          greater_than(0.0), sets)
            .with_set("asymmetric_ct", "tension/compression-asymmetric CT (W1 + H(I4-1) W2)", "eq 6.8; SPEC.md 6.3(e)",
                      {{"A10_1", 4.0}, {"A20_1", 0.0}, {"A30_1", 0.0}, {"A10_2", 6.0}, {"A20_2", 20.0},
                       {"A30_2", 200.0}, {"K", 1.0e3}});
        return t;
    }();
    return table;
}

IsochoricEnergy AsymmetricConnectiveTissue::isochoric(const Kinematics& k, double) const {
    const bool tension = k.I4 > 1.0;  // H(I4 - 1), H(0) = 0, at the current iterate
    PolynomialCoefficients c;
    c.C10 = p_.A10_1 + (tension ? p_.A10_2 : 0.0);
    c.C20 = p_.A20_1 + (tension ? p_.A20_2 : 0.0);
    c.C30 = p_.A30_1 + (tension ? p_.A30_2 : 0.0);
    return polynomial_energy(c, k.Ib1, k.Ib2);
}

LawSpec asymmetric_ct_law() { return law_spec<AsymmetricConnectiveTissue>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
