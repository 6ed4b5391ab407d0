// Sparse linear solvers behind one interface (SPEC.md §8: the Newton step
// K^ν Δu = −R^ν; DESIGN.md "Linear solvers").
//
// The Newton loop holds a `LinearSolver` and calls
//     analyze(K)    once per sparsity pattern (optional: factorize() does it on a new pattern),
//     factorize(K)  every iteration (the symbolic analysis is reused while the pattern is unchanged),
//     solve(b)      one right-hand side (solve_many(B): one per column),
// and reads info() to learn which backend did the work; it never needs to know
// which one it has.
//
// Backends
//   "cholmod"  CHOLMOD supernodal LL^T (SPD tangents; BLAS-3, the fastest)
//   "ldlt"     CHOLMOD simplicial LDL^T without pivoting (symmetric, possibly indefinite)
//   "umfpack"  UMFPACK LU with partial pivoting (any square matrix)
//   "krylov"   preconditioned CG / BiCGSTAB / GMRES (memory-light fallback)
//   "auto"     symmetric A: LL^T -> (not positive definite) UMFPACK; with
//              indefinite_fallback = "ldlt": LL^T -> LDL^T -> (zero/tiny pivot, or a solution that
//              fails the backward-error check) UMFPACK; non-symmetric A: UMFPACK.
//              Krylov when a direct factor would exceed max_factor_nnz or memory runs out.
//
// Storage convention: A is always passed as the FULL square matrix (both
// triangles) in Eigen's compressed column storage. Symmetric backends (CHOLMOD)
// read only the LOWER triangle (stype = -1) and ignore the strict upper part;
// they refuse a matrix that is not symmetric unless options.symmetry = "symmetric".
// A triangle-only matrix is NOT taken as symmetric: "auto" would see a
// non-symmetric matrix and solve the triangular system it is. Row indices
// within each column must be sorted (Eigen's compressed format guarantees it).
// Row i / column i is unknown i (3 i + c for component c of node i in mechanics).
//
// A solver object keeps a copy of A (the residual check, refinement and the
// lazy fallbacks need it) and its factors; it is not thread-safe (one per thread; the
// Python binding serializes the calls on one object with a mutex).
//
// Errors: InputError for non-square / empty / non-finite / wrong-size input;
// SolverError for singular matrices (zero or tiny pivot: the message suggests a
// free rigid-body mode), Krylov non-convergence (with the achieved residual),
// out-of-memory, and solutions that fail the backward-error check.
#pragma once

#include <memory>
#include <string>

#include "myoscale/core/types.hpp"

namespace myoscale::mechanics {

/// Tuning of every backend; defaults suit Newton tangents of SPEC.md §8.
struct LinearSolverOptions {
    /// "detect" (check |A - A^T| <= symmetry_tol·max|A|), "symmetric" (trust the caller), "general".
    std::string symmetry = "detect";
    double symmetry_tol = 1e-12;
    /// A pivot d_k with |d_k| < pivot_tol · max_i |A_i,p(k)| (the largest entry of its column) is
    /// "tiny": for LL^T and LU the matrix is singular to working precision. Measured: free
    /// (rigid-mode) spring networks of 648-5184 unknowns give 1e-15..1.4e-13, growing ~ with n;
    /// constrained ones 0.3-0.7; a slender NL-3-like beam is estimated near 1e-7.
    double pivot_tol = 1e-10;
    /// Accept a direct solution when its normwise backward error
    /// ||b - A x||_inf / (||A||_inf ||x||_inf + ||b||_inf) is below this, after at most
    /// refinement_steps of iterative refinement.
    double backward_error_tol = 1e-10;
    int refinement_steps = 2;
    /// "auto" uses Krylov instead of a direct factor predicted to hold more nonzeros (<= 0: no limit).
    double max_factor_nnz = 0.0;
    /// "auto": start later factorizations at the backend that worked last time (saves a
    /// failed LL^T per Newton iteration when the tangent stays indefinite).
    bool sticky_fallback = false;
    /// "auto" on a symmetric matrix that is not positive definite: "umfpack" (default: multifrontal
    /// LU with partial pivoting and BLAS-3; measured on the 10,648-node active-muscle tangent:
    /// 57 s vs 264-287 s for simplicial LDL^T) or "ldlt" (CHOLMOD simplicial LDL^T first, half the
    /// factor memory, no pivoting; then UMFPACK).
    std::string indefinite_fallback = "umfpack";
    /// Fill-reducing ordering of the CHOLMOD backends: "default" (CHOLMOD's choice: AMD, and METIS
    /// when AMD's fill is high), "amd", "metis", "nesdis" (CHOLMOD's nested dissection).
    /// UMFPACK: "amd" (AMD/COLAMD), "metis", otherwise UMFPACK's CHOLMOD-style choice (AMD, then
    /// METIS when the fill is high; "nesdis" is not available in UMFPACK and means that choice).
    std::string ordering = "default";
    /// apply_factor() (the preconditioner apply of method newton_krylov) with the supernodal LL^T
    /// factor: "double", or "single" (a float32 copy of the factor, made at the first apply after
    /// each factorization: half the memory traffic of the bandwidth-bound triangular solves;
    /// +4 bytes per factor entry). solve() and solve_many() stay double.
    std::string apply_precision = "double";
    // Krylov
    std::string krylov_method = "bicgstab";    ///< "cg" (SPD only), "bicgstab", "gmres"
    std::string preconditioner = "ilut";       ///< "ilut", "ic" (incomplete Cholesky), "jacobi", "none"
    double tol = 1e-10;                        ///< relative residual ||b - A x||_2 / ||b||_2
    Index max_iterations = 2000;
    Index gmres_restart = 50;
    double ilut_drop_tol = 1e-4;
    int ilut_fill_factor = 10;
};

/// What the solver did last (read after factorize()/solve()).
struct LinearSolverInfo {
    std::string kind;            ///< requested: auto, cholmod, ldlt, umfpack, krylov
    std::string backend;         ///< used for the current factorization, e.g. "cholmod_supernodal_llt"
    std::string ordering;        ///< fill-reducing ordering the backend used ("amd", "metis", "colamd", ...)
    Index n = 0;                 ///< unknowns
    Index nnz = 0;               ///< stored entries of A (both triangles)
    bool symmetric = false;      ///< A was treated as symmetric
    double factor_nnz = 0.0;     ///< nonzeros of L (CHOLMOD), L+U (UMFPACK), preconditioner (Krylov); after analyze() alone: the prediction
    double factor_memory_bytes = 0.0;  ///< backend's own peak memory estimate
    double factor_flops = 0.0;   ///< floating-point operations of one numeric factorization (direct)
    Index analyses = 0;          ///< symbolic analyses done (all backends)
    Index factorizations = 0;    ///< successful numeric factorizations
    Index solves = 0;            ///< right-hand sides solved
    Index fallbacks = 0;         ///< backend switches since the last factorize() (including in solve())
    Index total_fallbacks = 0;
    std::string fallback_reason; ///< why the last switch happened ("" if none)
    double min_pivot_ratio = 0.0;  ///< min_k |d_k| / max|A_:,p(k)| of the current factor (direct)
    Index min_pivot_index = -1;    ///< unknown (original numbering) of that pivot
    Index iterations = 0;        ///< Krylov iterations of the last solve (max over columns)
    double residual = 0.0;       ///< relative residual ||b - A x||_2 / ||b||_2 of the last solve (max)
    double backward_error = 0.0; ///< normwise backward error of the last solve (max over columns)
    /// Wall times: the most recent symbolic analysis, the last factorize() without its analyses,
    /// the last solve().
    double analyze_seconds = 0.0, factorize_seconds = 0.0, solve_seconds = 0.0;
};

/// The one interface the Newton loop sees.
class LinearSolver {
public:
    virtual ~LinearSolver() = default;
    /// Symbolic analysis (ordering, elimination tree) of A's pattern; values are not used.
    virtual void analyze(const SparseMatrixCSC& A) = 0;
    /// Numeric factorization; re-analyzes only if A's pattern differs from the analyzed one.
    virtual void factorize(const SparseMatrixCSC& A) = 0;
    /// x = A^{-1} b for the last factorized A.
    virtual VectorXd solve(const VectorXd& b) = 0;
    /// One solution column per right-hand-side column (a distinct name, so that expressions
    /// such as solve(-R) are never ambiguous).
    virtual MatrixXd solve_many(const MatrixXd& B) = 0;
    /// x = A^{-1} b with the current factor applied ONCE: no refinement, no backward-error or
    /// residual bookkeeping (each costs a product with A) and no finiteness check of b. For a
    /// preconditioner inside a Krylov method whose own residual is exact (newton_krylov.hpp);
    /// x is resized (a reused x saves the allocation). Iterative backends: solve(b).
    virtual void apply_factor(const VectorXd& b, VectorXd& x) { x = solve(b); }
    /// Relative-residual target of an iterative backend for the following solves, in
    /// [options.tol, 1): Newton's forcing term (inexact Newton: the step need only be as
    /// accurate as the next residual requires). Direct backends ignore it.
    virtual void set_iterative_tolerance(double tol) = 0;
    /// True when the current factorization is an iterative (Krylov) one.
    virtual bool iterative() const = 0;
    /// The requested kind ("auto", ...); info().backend names the backend actually used.
    virtual std::string name() const = 0;
    virtual const LinearSolverInfo& info() const = 0;
};

/// The factory: kind is "auto", "cholmod", "ldlt", "umfpack" or "krylov" (InputError otherwise;
/// options are validated here too).
std::unique_ptr<LinearSolver> make_linear_solver(const std::string& kind,
                                                 const LinearSolverOptions& options = {});

/// Throws InputError unless the options are in range (called by make_linear_solver).
void validate(const LinearSolverOptions& options);

/// Build the CSC matrix from CSR arrays (scipy.sparse.csr_matrix: indptr, indices, data),
/// checking the structure (monotone indptr, column indices in range, sorted without
/// duplicates within each row) and finiteness; throws InputError naming the first bad entry.
SparseMatrixCSC csc_from_csr(Index n_rows, Index n_cols, const std::int64_t* indptr,
                             const std::int64_t* indices, const double* data);

}  // namespace myoscale::mechanics
