// Follower pressure on boundary faces, total-Lagrangian nominal form (SPEC.md §8
// lists "follower pressure loads with their consistent tangent"; issue 5).
//
// A pressure p (N/cm^2, positive = pushes into the body, along -n) on a face
// with outward reference normal N and reference area dA0 exerts, by Nanson's
// formula n da = J F^{-T} N dA0 = cof(F) N dA0, the force on the body
//
//   f = -p cof(F) N dA0,   F = I + sum_K u_K (x) grad Psi_K(x_q)
//
// evaluated at the boundary-face quadrature points x_q of the SCNI cells with
// the RK shape-function gradients there (not the smoothed b~: the face point is
// not a cell centre). With R = R_int - f_ext + R_pen, the pressure adds
//
//   R_iI  += t sum_q p_q w_q Psi_I(x_q) cof(F_q)_iJ N_qJ
//   K_iIkK += t sum_q p_q w_q Psi_I(x_q) [d cof_iJ / d F_kL] N_qJ dPsi_K/dX_L(x_q)
//
// with d cof(F)_iJ / d F_kL = eps_ikl eps_JLM F_lM (= J (F^-T_iJ F^-T_kL -
// F^-T_iL F^-T_kJ) for det F != 0), valid for any F. t is the load factor. The
// tangent is not symmetric in general (the load has no potential unless the
// loaded surface is closed or its edges are held), so the linear solver must
// be a general one (UMFPACK); newton.cpp arranges that.
#pragma once
#include <vector>
#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/mechanics/kinematics.hpp"

namespace myoscale::mechanics {

struct PressureLoad {
    /// Psi_I(x_q) and grad Psi_I(x_q): n_points x n_nodes, width 4 (Psi, d/dX, d/dY, d/dZ)
    meshfree::CsrRows shape;
    std::vector<double> normals;    ///< N_q, n_points x 3, unit outward reference normals
    std::vector<double> weights;    ///< dA0_q = Gauss weight x face area (cm^2), >= 0
    std::vector<double> pressure;   ///< p_q at full load (N/cm^2)
    Index n_points() const { return shape.n_rows; }
    bool empty() const { return shape.n_rows == 0; }
};

/// Shapes, finiteness, unit normals, weights >= 0, column range.
void validate(const PressureLoad& load, Index n_nodes);

/// F at every pressure point, n_points x 9 row-major.
std::vector<double> pressure_point_deformation_gradients(const PressureLoad& load, const VectorXd& u);

/// cof(F) = det(F) F^{-T} (row-major 3x3), computed without inverting F.
Mat3 cofactor(const Mat3& F);

/// Add the pressure part of R (scaled by the load factor) and, if K != nullptr,
/// its tangent (K carries `pattern`, which must include load.shape's rows).
/// f_ext (if given) receives the pressure force t f (the external-force sense,
/// opposite to its contribution to R), for the convergence reference.
void add_pressure(const PressureLoad& load, const VectorXd& u, double load_factor, VectorXd& R, VectorXd* f_ext,
                  const TangentPattern* pattern, SparseMatrixCSC* K);

}  // namespace myoscale::mechanics
