// Compressible neo-Hookean law (test material; formulas in neo_hookean.hpp).
#include "myoscale/mechanics/materials/neo_hookean.hpp"

#include <cmath>

namespace myoscale::mechanics {

const StructTable<NeoHookean::Parameters>& NeoHookean::parameter_table() {
    static const StructTable<Parameters> table = [] {
        const std::string src = "compressible neo-Hookean (Bonet & Wood, eq 6.28); test material of issue #11";
        const std::string sets = "the named set neo_hookean";
        StructTable<Parameters> t("neo_hookean", "Compressible neo-Hookean: (mu/2)(I1-3) - mu ln J + (lambda/2)(ln J)^2",
                                  src);
        t.add_required(&Parameters::mu, "mu", stress_unit(), "shear modulus (Lame mu)", src, greater_than(0.0), sets)
            .add_required(&Parameters::lambda, "lambda", stress_unit(), "Lame lambda", src, at_least(0.0), sets)
            .with_set("neo_hookean", "rubber-like test material (nu = 0.45)", src, {{"mu", 10.0}, {"lambda", 90.0}});
        return t;
    }();
    return table;
}

void NeoHookean::evaluate_kinematics(const Kinematics& k, double, MaterialResponse& out, bool tangent) const {
    const double lnJ = std::log(k.J);
    const double mu = p_.mu, lambda = p_.lambda;
    const Mat3 I = Mat3::Identity();
    out.S = mu * (I - k.Cinv) + lambda * lnJ * k.Cinv;
    out.P = mu * (k.F - k.Finv_t) + lambda * lnJ * k.Finv_t;
    out.sigma = out.P * k.F.transpose() / k.J;
    out.W = 0.5 * mu * (k.I1 - 3.0) - mu * lnJ + 0.5 * lambda * lnJ * lnJ;
    if (!tangent) return;
    // λ C⁻¹⊗C⁻¹ over the basis {F C⁻¹ = F⁻ᵀ}; 2(μ − λ ln J) C⁻¹⊙C⁻¹ (coefficient halved).
    Eigen::Matrix<double, 9, 1> G;
    G.col(0) = flatten(k.Finv_t);
    const Eigen::Matrix<double, 1, 1> a(lambda);
    const PushedOdot odot[1] = {{mu - lambda * lnJ, I, k.Cinv, k.Finv_t, k.Finv_t}};
    assemble_symmetric_tangent<1, 1>(out.A.m, G, a, odot, out.S);
}

LawSpec neo_hookean_law() { return law_spec<NeoHookean>(); }  // the registry entry (registry.cpp)

}  // namespace myoscale::mechanics
