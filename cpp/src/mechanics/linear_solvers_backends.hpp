// Internal interface of the linear-solver backends (CHOLMOD, UMFPACK, Krylov).
// The policy layer (linear_solvers.cpp) owns the matrix copy, validation,
// fallback order and the backward-error check; a backend only analyzes,
// factorizes and solves, and reports failures as BackendFailure so that the
// policy can decide whether to fall back or to give up (see linear_solvers.hpp).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "myoscale/mechanics/linear_solvers.hpp"

namespace myoscale::mechanics::linsolve_detail {

enum class Failure {
    NotPositiveDefinite,  ///< LL^T met a pivot <= 0
    ZeroPivot,            ///< exact zero pivot
    TinyPivot,            ///< |pivot| < pivot_tol * column scale (singular to working precision)
    OutOfMemory,
    TooLarge,             ///< integer overflow of the factor size, or above max_factor_nnz
    OverBudget,           ///< the symbolic analysis predicts a factor above the memory budget (core/memory.hpp)
    Other,
};

struct BackendFailure : std::runtime_error {
    BackendFailure(Failure k, const std::string& msg, Index pivot_index = -1, double pivot_ratio = 0.0)
        : std::runtime_error(msg), kind(k), index(pivot_index), ratio(pivot_ratio) {}
    Failure kind;
    Index index;   ///< unknown (original numbering) of the failing pivot, -1 if unknown
    double ratio;  ///< |pivot| / column scale
};

/// Smallest pivot of a direct factor relative to the largest entry of its column.
struct PivotReport {
    double min_ratio = 0.0;
    Index index = -1;
};

class Backend {
public:
    virtual ~Backend() = default;
    virtual std::string name() const = 0;
    virtual void analyze(const SparseMatrixCSC& A) = 0;
    /// Nonzeros of the factor predicted by analyze() (0 if unknown).
    virtual double predicted_factor_nnz() const = 0;
    /// Bytes of the numeric factor predicted by analyze() (0 if unknown; issue 15).
    virtual double predicted_memory_bytes() const { return 0.0; }
    /// col_max[j] = max_i |A_ij| (original numbering), for the pivot test.
    virtual void factorize(const SparseMatrixCSC& A, const VectorXd& col_max) = 0;
    /// X = A^{-1} B with the current factor; A is the factorized matrix (UMFPACK refines with it).
    virtual void solve(const SparseMatrixCSC& A, const MatrixXd& B, MatrixXd& X) = 0;
    /// One right-hand side, x = A^{-1} b (LinearSolver::apply_factor); default: solve() on a column.
    virtual void solve_vector(const SparseMatrixCSC& A, const VectorXd& b, VectorXd& x) {
        MatrixXd X;
        solve(A, b, X);
        x = X.col(0);
    }
    virtual double factor_nnz() const = 0;
    virtual double memory_bytes() const = 0;
    virtual PivotReport pivots() const { return {}; }
    virtual std::string ordering() const { return ""; }
    virtual double flops() const { return 0.0; }
    virtual bool iterative() const { return false; }
    virtual Index last_iterations() const { return 0; }
    /// Relative-residual target of iterative backends (direct ones ignore it).
    virtual void set_tolerance(double /*tol*/) {}
    Index analyzed_stamp = -1;  ///< pattern stamp of the last analysis (policy bookkeeping)
};

std::unique_ptr<Backend> make_cholmod_backend(bool supernodal_llt, const LinearSolverOptions& opt);
std::unique_ptr<Backend> make_umfpack_backend(const LinearSolverOptions& opt);
std::unique_ptr<Backend> make_krylov_backend(const LinearSolverOptions& opt);

/// "unknown 17 (node 5, component 2 if 3 unknowns per node)" style locator for messages.
std::string describe_unknown(Index i);

}  // namespace myoscale::mechanics::linsolve_detail
