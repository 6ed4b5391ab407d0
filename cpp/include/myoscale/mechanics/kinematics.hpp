// Kinematics of finite deformation (SPEC.md §6.1) and the fourth-order tensor
// algebra of §0 used by every hyperelastic law.
//
// Storage conventions (SPEC.md §0 asks for full-index accessors, no Voigt):
//  * a second-order tensor T is an Eigen 3x3 matrix; flattened row-major, T_iJ
//    sits at index 3i + J (so an N x 3 x 3 C-contiguous NumPy array is N x 9);
//  * a fourth-order tensor (the tangent A_iJkL = dP_iJ/dF_kL, or the material
//    tangent C_IJKL) is a 9x9 matrix with row 3i + J and column 3k + L, read
//    through Tensor4::operator()(i, J, k, L).
#pragma once

#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>

namespace myoscale::mechanics {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Mat9 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

/// Fourth-order tensor stored as 9x9 (row 3i+J, column 3k+L) with full-index access.
struct Tensor4 {
    Mat9 m = Mat9::Zero();
    double& operator()(int i, int J, int k, int L) { return m(3 * i + J, 3 * k + L); }
    double operator()(int i, int J, int k, int L) const { return m(3 * i + J, 3 * k + L); }
    void set_zero() { m.setZero(); }
};

/// Row-major flattening of a 3x3 tensor: v(3i + J) = T_iJ.
inline Vec9 flatten(const Mat3& T) {
    Vec9 v;
    for (int i = 0; i < 3; ++i)
        for (int J = 0; J < 3; ++J) v(3 * i + J) = T(i, J);
    return v;
}

/// (X ⊗ Y)_IJKL = X_IJ Y_KL (SPEC.md §0).
Tensor4 otimes(const Mat3& X, const Mat3& Y);
/// (X ⊙ Y)_IJKL = ½(X_IK Y_JL + X_IL Y_JK) (SPEC.md §0); 𝕀ˢ = I ⊙ I.
Tensor4 odot(const Mat3& X, const Mat3& Y);

/// Kinematic quantities of one point (SPEC.md §6.1), computed once and shared
/// by the stress and the tangent of every law.
struct Kinematics {
    Mat3 F;      ///< deformation gradient
    Mat3 C;      ///< right Cauchy-Green tensor FᵀF
    Mat3 Cinv;   ///< C⁻¹
    Mat3 Finv_t; ///< F⁻ᵀ (= F C⁻¹)
    Vec3 N;      ///< unit fibre direction, reference configuration (zero if the law needs none)
    double J;    ///< det F
    double I1, I2, I4;          ///< tr C, ½(I1² − tr C²), N·CN
    double Ib1, Ib2, Ib4;       ///< isochoric invariants J^{-2/3}I1, J^{-4/3}I2, J^{-2/3}I4
    double J23, J43;            ///< J^{-2/3}, J^{-4/3}
};

/// Kinematics of F with unit fibre N. Requires det F > 0 (the caller checks).
Kinematics compute_kinematics(const Mat3& F, const Vec3& N);

/// Orthonormal material frame (f, s, n) as columns, built from the fibre
/// direction as in SPEC.md §1.5: s = normalised f × (global axis least aligned
/// with f, first such axis on ties), n = f × s.
Mat3 fibre_frame(const Vec3& f);

/// Push a material tangent and S forward to A_iJkL = F_iP F_kQ ℂ_PJQL + δ_ik S_JL (eq 5.20).
/// Reference implementation over the full 4th-order tensor (used by tests and
/// by laws whose ℂ is not expressed in the basis form below).
Tensor4 first_elasticity_tensor(const Mat3& F, const Tensor4& Cmat, const Mat3& S);

// --- Pushed-forward building blocks -----------------------------------------
// Every tangent of SPEC.md §6.2–6.3 is a combination of X⊗Y and X⊙Y with
// symmetric X, Y. Their images under A_iJkL = F_iP F_kQ ℂ_PJQL are
//   X⊗Y  ->  (FX)_iJ (FY)_kL
//   X⊙Y  ->  ½[(F X Fᵀ)_ik Y_JL + (FX)_iL (FY)_kJ]
// so A is assembled directly from a few 3x3 products, without forming ℂ;
// this is where the per-point cost is saved.

/// One pushed X⊙Y term of a tangent: coef · ½[(FXFᵀ)_ik Y_JL + (FX)_iL (FY)_kJ].
struct PushedOdot {
    double coef;
    Mat3 FXFt, Y, FX, FY;
};

/// The whole first elasticity tensor in one pass (the hot path of every law):
///   A = G a Gᵀ + Σ_d odot_d + δ_ik S_JL,
/// where column x of G is vec(F X_x) and a (symmetric) holds the X⊗Y
/// coefficients. A of a hyperelastic law has the major symmetry
/// A_iJkL = A_kLiJ (it is ∂²W/∂F∂F), so only the upper triangle (45 of 81
/// entries) is computed and then mirrored; this halves the cost per point.
/// Requires each odot list to be symmetric as a whole (FX = FY, or pairs
/// such as M⊙I + I⊙M), which holds for every tangent of SPEC.md §6.
template <int M, std::size_t D>
void assemble_symmetric_tangent(Mat9& A, const Eigen::Matrix<double, 9, M>& G, const Eigen::Matrix<double, M, M>& a,
                                const PushedOdot (&odot)[D], const Mat3& S) {
    const Eigen::Matrix<double, 9, M> H = G * a;
    for (int i = 0; i < 3; ++i)
        for (int J = 0; J < 3; ++J) {
            const int r = 3 * i + J;
            for (int k = i; k < 3; ++k)
                for (int L = (k == i ? J : 0); L < 3; ++L) {
                    const int c = 3 * k + L;
                    double v = H.row(r).dot(G.row(c));
                    for (std::size_t d = 0; d < D; ++d)
                        v += odot[d].coef * (odot[d].FXFt(i, k) * odot[d].Y(J, L) + odot[d].FX(i, L) * odot[d].FY(k, J));
                    if (i == k) v += S(J, L);
                    A(r, c) = v;
                    A(c, r) = v;
                }
        }
}

}  // namespace myoscale::mechanics
