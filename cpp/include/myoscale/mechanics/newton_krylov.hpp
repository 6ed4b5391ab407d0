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
#include <vector>
#include "myoscale/core/types.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"

namespace myoscale::mechanics {

struct GmresResult {
    bool converged = false;
    Index iterations = 0;   ///< matrix-vector products (= preconditioner applications)
    double residual = 0.0;  ///< ||b - A x||_2 / ||b||_2 (the Arnoldi estimate at the end)
};

/// M^-1 v written into out (resized by the callee; reused between calls).
using PreconditionFn = std::function<void(const VectorXd& v, VectorXd& out)>;

/// Solve A x = b by right-preconditioned restarted GMRES from x = 0; precond(v, out): out = M^-1 v.
/// Polls for Ctrl-C every iteration (check_interrupt). x holds the last iterate. The products
/// with A run on `threads` (core/parallel.hpp) over column blocks fixed by A's size alone, added
/// in block order: the same bits for every thread count (not those of a serial A * v).
GmresResult gmres_right(const SparseMatrixCSC& A, const PreconditionFn& precond, const VectorXd& b, VectorXd& x,
                        double tol, Index restart, Index max_iterations, int threads = 1);
/// The same with precond(v) = M^-1 v returned.
GmresResult gmres_right(const SparseMatrixCSC& A, const std::function<VectorXd(const VectorXd&)>& precond,
                        const VectorXd& b, VectorXd& x, double tol, Index restart, Index max_iterations);

/// y = A x for CSC A over column blocks (gmres_right's product): the block count depends on
/// A's nonzeros only, each block sums into its own buffer (one thread per block), the buffers are
/// added in block order. Memory: (blocks - 1) vectors of A.rows() doubles.
class BlockSpmv {
public:
    BlockSpmv(const SparseMatrixCSC& A, int threads);
    void apply(const VectorXd& x, VectorXd& y);
    int blocks() const { return static_cast<int>(bounds_.size()) - 1; }

private:
    const SparseMatrixCSC& A_;
    int threads_;
    std::vector<Index> bounds_;  ///< column ranges [bounds_[b], bounds_[b + 1])
    std::vector<VectorXd> parts_;
};

/// The factor of the projected tangent and its bookkeeping.
struct ProjectedFactor {
    explicit ProjectedFactor(const LinearSolverOptions& options);
    /// Factor K+ (counts a refactorization); SolverError when K+ is not positive definite
    /// (a rigid mode left free by the boundary conditions).
    void refactor(const SparseMatrixCSC& K_spd);
    VectorXd solve(const VectorXd& b) { return solver->solve(b); }
    /// out = K+^-1 v, the factor applied once (LinearSolver::apply_factor): GMRES's preconditioner.
    void apply(const VectorXd& v, VectorXd& out) { solver->apply_factor(v, out); }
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
    // the excess-iteration rule (newton.hpp, NewtonOptions::refactor_excess): GMRES's
    // convergence rate on this factor's first solve (decades per iteration; 0: none yet) and the
    // iterations its later solves took beyond that rate; reset by refactor(), carried by checkpoints
    double fresh_rate = 0.0;
    double excess_iterations = 0.0;
    /// A refactorization's estimated cost in GMRES iterations (set by refactor(), from the factor's
    /// statistics; 0: unknown): (kFlopsPerByte x its flops + kAssemblyBytes x nnz(K+)) / (16 nnz(L) +
    /// 12 nnz(K+)), the bytes a GMRES iteration moves (the factor twice, the tangent once). The
    /// factorization is flop bound, the iteration bandwidth bound, and K+'s assembly (its per-cell
    /// eigen-decompositions: about one tangent assembly) costs per entry of K. The two constants were
    /// measured on the 2-core development machine at the 3D-1 size (10,353 nodes: 1.0e11 flops,
    /// nnz(L) 48.2 M, nnz(K) 9.8 M; 2.33 s idle against 47-52 ms per GMRES iteration, and ~0.3 s per
    /// tangent assembly): 0.41 x 113 + 5.3 = 52 iterations. It grows with the model (~70,000 nodes:
    /// ~190), and at small sizes the assembly term dominates (the factor has little fill there).
    double cost_iterations = 0.0;
    static constexpr double kFlopsPerByte = 0.41;
    static constexpr double kAssemblyBytes = 480.0;
    /// Account one converged GMRES solve (iterations, final relative residual); true when the excess
    /// reaches `limit` (> 0), i.e. the factor is stale.
    bool count_excess(Index iterations, double residual, double limit);
};

}  // namespace myoscale::mechanics
