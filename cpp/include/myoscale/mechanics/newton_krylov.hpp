// Newton-Krylov pieces for the mechanics Newton loop (issue 15; an extension, not in SPEC.md).
//
// * gmres_right: restarted GMRES(m) with right preconditioning, A M^-1 y = b, x = M^-1 y,
//   x0 = 0 (Saad, Iterative Methods for Sparse Linear Systems, 2nd ed., Alg. 9.5: Arnoldi with
//   modified Gram-Schmidt, Givens rotations). Right preconditioning keeps the monitored residual
//   the true one, ||b - A x||_2 <= tol ||b||_2, whatever M is.
// * ProjectedFactor: the CHOLMOD supernodal LL^T factor of the projected (SPD) tangent K+
//   (assembly.hpp), kept across Newton iterations and load steps, with the count of its
//   refactorizations. Newton (newton.hpp) uses it as GMRES's preconditioner on the exact
//   tangent ("newton_krylov") or as the Newton matrix itself ("modified").
#pragma once
#include <functional>
#include <memory>
#include "myoscale/core/types.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"

namespace myoscale::mechanics {

struct GmresResult {
    bool converged = false;
    Index iterations = 0;   ///< matrix-vector products (= preconditioner applications)
    double residual = 0.0;  ///< ||b - A x||_2 / ||b||_2 (the Arnoldi estimate at the end)
};

/// Solve A x = b by right-preconditioned restarted GMRES from x = 0; precond(v) = M^-1 v.
/// Polls for Ctrl-C every iteration (check_interrupt). x holds the last iterate.
GmresResult gmres_right(const SparseMatrixCSC& A, const std::function<VectorXd(const VectorXd&)>& precond,
                        const VectorXd& b, VectorXd& x, double tol, Index restart, Index max_iterations);

/// The factor of the projected tangent and its bookkeeping.
struct ProjectedFactor {
    explicit ProjectedFactor(const LinearSolverOptions& options);
    /// Factor K+ (counts a refactorization); SolverError when K+ is not positive definite
    /// (a rigid mode left free by the boundary conditions).
    void refactor(const SparseMatrixCSC& K_spd);
    VectorXd solve(const VectorXd& b) { return solver->solve(b); }
    std::unique_ptr<LinearSolver> solver;
    bool valid = false;   ///< a factor exists
    bool stale = false;   ///< the policy asks for a new one at the next iteration
    bool direct = false;  ///< the Krylov -> direct rule fired on this factor (newton.hpp): exact-tangent steps
    // the state the factor was made at (set by Newton; sequence checkpoints carry it)
    VectorXd made_u;
    double made_load = 1.0;
    std::vector<double> made_alpha;  ///< per cell (empty: zero)
    Index refactorizations = 0;
    double factorize_seconds = 0.0;
};

}  // namespace myoscale::mechanics
