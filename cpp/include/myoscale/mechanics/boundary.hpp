// Penalty Dirichlet conditions and reactions (SPEC.md §8, eq 5.16):
//
//   Pi += (β/2) sum_B A_B sum_i m_Bi (u^h_i(x_B) - g_i(x_B))^2
//   R_iI += β sum_B Psi_I(x_B) m_Bi (u^h_i(x_B) - g_i(x_B)) A_B
//   K_iIkK += β sum_B Psi_I(x_B) Psi_K(x_B) m_Bi A_B δ_ik
//
// m_Bi in {0, 1} selects the constrained components of point B (fixed: all
// three; roller: the normal one; prescribed displacement: those given), so the
// penalty acts only on them. Boundary points B are the boundary nodes with
// their tributary face areas A_B. RK shape functions are not interpolating,
// hence u^h(x_B) = sum_I Psi_I(x_B) u_I, not u_B.
// Reaction of a point set S (the force the constraint exerts on the body):
//   r_i = -β sum_{B in S} m_Bi (u^h_i(x_B) - g_i(x_B)) A_B
// (sum_I Psi_I(x_B) = 1, so this is the sum over all nodes of the penalty force.)
#pragma once
#include <cstdint>
#include <string>
#include <vector>
#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/mechanics/assembly.hpp"
#include "myoscale/mechanics/kinematics.hpp"

namespace myoscale::mechanics {

struct PenaltyBoundary {
    meshfree::CsrRows psi;              ///< Psi_I(x_B): n_points x n_nodes, width 1
    std::vector<double> points;         ///< x_B, n_points x 3 (rigid-mode check)
    std::vector<double> areas;          ///< A_B (cm^2)
    std::vector<std::uint8_t> mask;     ///< n_points x 3: 1 = component constrained
    std::vector<double> g;              ///< n_points x 3 prescribed displacement at full load (cm)
    double beta = 0.0;                  ///< penalty parameter (N/cm^3)
    Index n_points() const { return psi.n_rows; }
};

/// SPEC.md §8 default: β = 10^3 E_max / s.
inline double default_penalty(double youngs_modulus_max, double spacing) {
    return 1e3 * youngs_modulus_max / spacing;
}

void validate(const PenaltyBoundary& bc, Index n_nodes);

/// Add the penalty residual (load factor scales g) to R, the penalty force
/// vector to f_pen (if given; same sign convention as R) and the penalty
/// tangent to K (if given; K carries `pattern`).
void add_penalty(const PenaltyBoundary& bc, const VectorXd& u, double load, VectorXd& R, VectorXd* f_pen,
                 const TangentPattern* pattern, SparseMatrixCSC* K);

/// Reaction force of a set of boundary points (indices into bc), see above.
Vec3 penalty_reaction(const PenaltyBoundary& bc, const VectorXd& u, double load,
                      const std::vector<std::int64_t>& point_set);

/// Rigid-body modes (3 translations, 3 rotations) the penalty does not
/// restrain: throws SolverError naming them. Checked before any factorization
/// (an unrestrained mode makes the tangent singular at u = 0).
void check_rigid_body_modes(const PenaltyBoundary& bc, double rel_tol = 1e-9);

}  // namespace myoscale::mechanics
