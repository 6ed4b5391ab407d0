// Stress and tangent of the decoupled invariant laws, SPEC.md §6.2.
#include "myoscale/mechanics/materials/decoupled.hpp"

#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics {

namespace {
constexpr int kI = 0, kC = 1, kCi = 2, kM = 3;  // basis {I, C, C⁻¹, N⊗N}
}

void require_positive_shear_modulus(const std::string& law, const std::string& formula, double mu) {
    if (!(std::isfinite(mu) && mu > 0.0))
        throw InputError(law + ": small-strain shear modulus " + formula + " must be > 0, got " +
                         format_number(mu));
}

void DecoupledMaterial::evaluate_kinematics(const Kinematics& k, double alpha, MaterialResponse& out,
                                            bool tangent) const {
    const IsochoricEnergy w = isochoric(k, alpha);
    const double J = k.J;
    const double p = K_ * (J - 1.0);   // U'
    const double pt = p + J * K_;      // p̃ = p + J U''

    // ∂Ī_a/∂C = Σ_x d(a, x) X over the basis (SPEC.md §6.2).
    Eigen::Matrix<double, 3, 4> d;
    d << k.J23, 0.0, -k.Ib1 / 3.0, 0.0,                    //
        k.J43 * k.I1, -k.J43, -2.0 * k.Ib2 / 3.0, 0.0,      //
        0.0, 0.0, -k.Ib4 / 3.0, k.J23;
    const Eigen::Vector3d Wa(w.d[0], w.d[1], w.d[2]);

    // S = 2 Σ W̄_a ∂Ī_a/∂C + J p C⁻¹
    Eigen::Vector4d s = 2.0 * d.transpose() * Wa;
    s(kCi) += J * p;

    const Mat3 M = k.N * k.N.transpose();
    const Vec3 aN = k.F * k.N;  // F N
    Mat3 FX[4];
    FX[kI] = k.F;
    FX[kC] = k.F * k.C;
    FX[kCi] = k.Finv_t;
    FX[kM] = aN * k.N.transpose();

    out.S = s(kI) * Mat3::Identity() + s(kC) * k.C + s(kCi) * k.Cinv + s(kM) * M;
    out.P = s(kI) * FX[kI] + s(kC) * FX[kC] + s(kCi) * FX[kCi] + s(kM) * FX[kM];
    out.sigma = out.P * k.F.transpose() / J;
    out.W = w.W + 0.5 * K_ * (J - 1.0) * (J - 1.0);
    if (!tangent) return;

    // ℂ = Σ a(x, y) X⊗Y + b_CiCi C⁻¹⊙C⁻¹ + b_II I⊙I; first 4 Σ W̄_ab ∂Ī_a/∂C ⊗ ∂Ī_b/∂C = 4 dᵀ W̄'' d.
    Eigen::Matrix3d Wab;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Wab(i, j) = w.dd[i][j];
    Eigen::Matrix4d a = 4.0 * d.transpose() * Wab * d;
    double b_CiCi = -2.0 * J * p;
    double b_II = 0.0;
    a(kCi, kCi) += J * pt;
    // 4 W̄_1 ∂²Ī1/∂C∂C
    const double c1 = 4.0 * w.d[0];
    a(kI, kCi) -= c1 * k.J23 / 3.0;
    a(kCi, kI) -= c1 * k.J23 / 3.0;
    a(kCi, kCi) += c1 * k.Ib1 / 9.0;
    b_CiCi += c1 * k.Ib1 / 3.0;
    // 4 W̄_2 ∂²Ī2/∂C∂C, with (I1 I − C) = I1·I − 1·C
    const double c2 = 4.0 * w.d[1];
    if (c2 != 0.0) {
        const double g = c2 * 2.0 * k.J43 / 3.0;
        a(kI, kCi) -= g * k.I1;
        a(kCi, kI) -= g * k.I1;
        a(kC, kCi) += g;
        a(kCi, kC) += g;
        a(kI, kI) += c2 * k.J43;
        b_II -= c2 * k.J43;
        a(kCi, kCi) += c2 * 4.0 * k.Ib2 / 9.0;
        b_CiCi += c2 * 2.0 * k.Ib2 / 3.0;
    }
    // 4 W̄_4 ∂²Ī4/∂C∂C
    const double c4 = 4.0 * w.d[2];
    if (c4 != 0.0) {
        a(kM, kCi) -= c4 * k.J23 / 3.0;
        a(kCi, kM) -= c4 * k.J23 / 3.0;
        a(kCi, kCi) += c4 * k.Ib4 / 9.0;
        b_CiCi += c4 * k.Ib4 / 3.0;
    }

    // Push forward: X⊗Y -> vec(FX) vec(FY)ᵀ (the G a Gᵀ part); C⁻¹⊙C⁻¹ with
    // F C⁻¹ Fᵀ = I and F C⁻¹ = F⁻ᵀ; I⊙I with F I Fᵀ = b.
    Eigen::Matrix<double, 9, 4> G;
    for (int x = 0; x < 4; ++x) G.col(x) = flatten(FX[x]);
    const PushedOdot odot[2] = {{0.5 * b_CiCi, Mat3::Identity(), k.Cinv, k.Finv_t, k.Finv_t},
                                {0.5 * b_II, k.F * k.F.transpose(), Mat3::Identity(), k.F, k.F}};
    assemble_symmetric_tangent<4, 2>(out.A.m, G, a, odot, out.S);
}

}  // namespace myoscale::mechanics
