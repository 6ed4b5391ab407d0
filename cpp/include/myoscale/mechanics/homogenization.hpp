// RVE homogenisation of a heterogeneous SCNI model (SPEC.md §10, dissertation §6.3, eqs 6.1-6.6).
//
// The RVE is a MechanicsProblem whose penalty term imposes the affine displacement
// u = (F0 - I) X on the whole boundary (eq 6.1; the term is an ordinary PenaltyTerm with
// per-point prescribed values g_B = (F0 - I) x_B). Given its equilibrium state u:
//
//   P̄ = (1/V) sum_L P(F~_L) V_L,   F̄ = (1/V) sum_L F~_L V_L,   V = sum_L V_L        (eqs 6.2-6.3)
//
// and the homogenised tangent by the nine fluctuation problems (eqs 6.5-6.6): for each unit
// macroscopic perturbation E^(kl) = e_k (x) e_l
//
//   K_T chi^(kl) = -G^(kl),   G^(kl)_iI = sum_L A_iJkl(F~_L) b~_JI(x_L) V_L,
//   A^h_iJkl = (1/V) sum_L [A_iJkl + A_iJmN sum_I b~_NI chi^(kl)_mI] V_L
//            = Ā_iJkl + (1/V) G^(iJ) . chi^(kl)       (A_iJmN = A_mNiJ: major symmetry),
//
// K_T the converged tangent including the penalty (homogeneous boundary data: the penalty
// tangent does not depend on g). K_T is factored ONCE (linear_solvers.hpp: "auto" = CHOLMOD
// LL^T, UMFPACK where an active RVE's tangent is indefinite) and the nine right-hand sides
// are one solve_many: nine solves, not nine factorizations.
//
// SCNI integration consistency (§10): for ANY u,
//   (1/V) sum_L F~_L V_L = I + (1/V) sum_I u_I (x) ∫_∂Ω Psi_I N dΓ,
// checked with boundary_average_gradient (face quadrature points x_q, weights w_q, outward
// normals N_q of the SCNI cells' boundary faces: I + (1/V) sum_q w_q u^h(x_q) (x) N_q).
//
// Conventions: 3x3 tensors row-major (T_iJ at 3i + J); A 9x9 row-major A[(3i+J)*9 + 3k+L].
// Memory: G and chi are 2 x 9 x 3N doubles (checked against the memory budget), plus the
// tangent and its factor (as one Newton iteration).
#pragma once
#include <array>
#include <string>
#include <vector>
#include "myoscale/core/types.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"
#include "myoscale/mechanics/problem.hpp"

namespace myoscale::mechanics {

struct HomogenizationOptions {
    bool tangent = true;                  ///< also compute A^h (the nine chi problems)
    std::string linear_solver = "auto";   ///< kind of linear_solvers.hpp for K_T
    int threads = 0;
};

struct HomogenizedResponse {
    std::array<double, 9> P{};            ///< P̄ (N/cm^2)
    std::array<double, 9> F{};            ///< F̄ (volume average of F~)
    std::vector<double> A;                ///< A^h, 81 values (empty unless options.tangent)
    double volume = 0.0;                  ///< V = sum_L V_L
    std::string linear_backend;           ///< backend that factored K_T
    double stress_seconds = 0.0;          ///< the averages
    double assembly_seconds = 0.0;        ///< K_T and G
    double factorize_seconds = 0.0;       ///< the one factorization
    double solve_seconds = 0.0;           ///< the nine solves and A^h
};

/// Per-cell material response at u (activation per cell in `at`, clamped to [0, 1]):
/// P (n_cells x 9) and, if tangent, A (n_cells x 81).
void cell_responses(const MechanicsProblem& problem, const VectorXd& u, const LoadPoint& at, bool tangent,
                    std::vector<double>& P, std::vector<double>* A, int threads = 0);

/// G (3 n_nodes x 9, column kl = 3k + l): G^(kl)_iI = sum_L A_iJkl b~_JI V_L.
MatrixXd tangent_loads(const ScniModel& model, const std::vector<double>& A);

/// P̄, F̄ and (options.tangent) A^h at the state u (see the top of this file). Throws
/// NumericalError if a result is not finite, SolverError if K_T cannot be factored.
HomogenizedResponse homogenize(const MechanicsProblem& problem, const VectorXd& u, const LoadPoint& at,
                               const HomogenizationOptions& options = {});

/// I + (1/V) sum_q w_q u^h(x_q) (x) N_q (9 values): psi (Q x n_nodes, width 1) at the boundary-face
/// quadrature points, weights w_q (Q), normals N_q (Q x 3, outward), V the RVE volume.
std::array<double, 9> boundary_average_gradient(const meshfree::CsrRows& psi, const std::vector<double>& weights,
                                                const std::vector<double>& normals, double volume,
                                                const VectorXd& u);

}  // namespace myoscale::mechanics
