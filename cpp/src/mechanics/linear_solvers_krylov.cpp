// Preconditioned Krylov backend (CG, BiCGSTAB, GMRES from Eigen) with ILUT,
// incomplete Cholesky, Jacobi or no preconditioner, chosen at run time. The
// memory-light fallback when a direct factor would not fit (SPEC.md §8).
// Convergence is judged on the TRUE relative residual ||b - A x||_2 / ||b||_2
// (not the solver's recurrence), and a SolverError carries the achieved value.
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/OrderingMethods>
#include <unsupported/Eigen/IterativeSolvers>

#include <algorithm>
#include <cmath>

#include "linear_solvers_backends.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics::linsolve_detail {

namespace {

/// A preconditioner M^{-1} applied to a vector.
struct PreconditionerImpl {
    virtual ~PreconditionerImpl() = default;
    virtual void apply(const VectorXd& in, VectorXd& out) const = 0;
    virtual double nnz() const = 0;
};

struct NoPreconditioner final : PreconditionerImpl {
    void apply(const VectorXd& in, VectorXd& out) const override { out = in; }
    double nnz() const override { return 0.0; }
};

struct JacobiPreconditioner final : PreconditionerImpl {
    explicit JacobiPreconditioner(const SparseMatrixCSC& A) : inv(A.diagonal()) {
        for (Index i = 0; i < inv.size(); ++i) inv[i] = inv[i] != 0.0 ? 1.0 / inv[i] : 1.0;
    }
    void apply(const VectorXd& in, VectorXd& out) const override { out = inv.cwiseProduct(in); }
    double nnz() const override { return static_cast<double>(inv.size()); }
    VectorXd inv;
};

struct IlutPreconditioner final : PreconditionerImpl {
    IlutPreconditioner(const SparseMatrixCSC& A, double drop, int fill) {
        ilut.setDroptol(drop);
        ilut.setFillfactor(fill);
        ilut.compute(A);
        if (ilut.info() != Eigen::Success)
            throw SolverError("krylov: the ILUT preconditioner failed (zero pivot); try preconditioner='jacobi'");
        fill_bound = static_cast<double>(A.nonZeros()) * fill;
    }
    void apply(const VectorXd& in, VectorXd& out) const override { out = ilut.solve(in); }
    double nnz() const override { return fill_bound; }  // upper bound: Eigen does not expose the count
    Eigen::IncompleteLUT<double, int> ilut;
    double fill_bound = 0.0;
};

struct IcPreconditioner final : PreconditionerImpl {
    explicit IcPreconditioner(const SparseMatrixCSC& A) {
        ic.compute(A);
        if (ic.info() != Eigen::Success)
            throw SolverError("krylov: the incomplete Cholesky preconditioner failed (matrix not SPD?); "
                              "try preconditioner='ilut'");
    }
    void apply(const VectorXd& in, VectorXd& out) const override { out = ic.solve(in); }
    double nnz() const override { return static_cast<double>(ic.matrixL().nonZeros()); }
    Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::AMDOrdering<int>> ic;
};

/// Adapter with the interface Eigen's iterative solvers expect from a
/// preconditioner type; the actual preconditioner is built by the backend.
class RuntimePreconditioner {
public:
    using StorageIndex = int;
    RuntimePreconditioner() = default;
    template <class M>
    RuntimePreconditioner& analyzePattern(const M&) { return *this; }
    template <class M>
    RuntimePreconditioner& factorize(const M&) { return *this; }
    template <class M>
    RuntimePreconditioner& compute(const M&) { return *this; }
    Eigen::ComputationInfo info() const { return Eigen::Success; }
    template <class Rhs>
    VectorXd solve(const Eigen::MatrixBase<Rhs>& b) const {
        // Applied once per Krylov iteration: the place to poll for Ctrl-C (a clock read;
        // Interrupted leaves the factorization intact).
        check_interrupt("Krylov iterations");
        VectorXd in = b, out;
        impl_->apply(in, out);
        return out;
    }
    void set(const PreconditionerImpl* p) { impl_ = p; }

private:
    const PreconditionerImpl* impl_ = nullptr;
};

using CgSolver = Eigen::ConjugateGradient<SparseMatrixCSC, Eigen::Lower | Eigen::Upper, RuntimePreconditioner>;
using BicgstabSolver = Eigen::BiCGSTAB<SparseMatrixCSC, RuntimePreconditioner>;
using GmresSolver = Eigen::GMRES<SparseMatrixCSC, RuntimePreconditioner>;

template <class Solver>
class KrylovBackend final : public Backend {
public:
    KrylovBackend(const std::string& method, const LinearSolverOptions& opt) : method_(method), opt_(opt) {}

    std::string name() const override { return "krylov_" + method_ + "_" + opt_.preconditioner; }
    bool iterative() const override { return true; }
    void analyze(const SparseMatrixCSC&) override {}
    double predicted_factor_nnz() const override { return 0.0; }

    void factorize(const SparseMatrixCSC& A, const VectorXd&) override {
        const std::string& p = opt_.preconditioner;
        if (p == "ilut")
            precond_ = std::make_unique<IlutPreconditioner>(A, opt_.ilut_drop_tol, opt_.ilut_fill_factor);
        else if (p == "ic")
            precond_ = std::make_unique<IcPreconditioner>(A);
        else if (p == "jacobi")
            precond_ = std::make_unique<JacobiPreconditioner>(A);
        else
            precond_ = std::make_unique<NoPreconditioner>();
        // compute() every time: Eigen keeps a view of A's arrays, which move when the pattern changes.
        solver_.compute(A);
        solver_.preconditioner().set(precond_.get());
        configure();
    }

    void solve(const SparseMatrixCSC& A, const MatrixXd& B, MatrixXd& X) override {
        X.resize(B.rows(), B.cols());
        iterations_ = 0;
        for (Index j = 0; j < B.cols(); ++j) X.col(j) = solve_column(A, B.col(j));
    }

    double factor_nnz() const override { return precond_ ? precond_->nnz() : 0.0; }
    double memory_bytes() const override { return 12.0 * factor_nnz(); }
    Index last_iterations() const override { return iterations_; }
    void set_tolerance(double tol) override {
        opt_.tol = tol;
        configure();
    }

private:
    void configure();

    /// Restart from the current iterate while the true residual is above tol and iterations remain.
    VectorXd solve_column(const SparseMatrixCSC& A, const VectorXd& b) {
        const double bnorm = b.norm();
        VectorXd x = VectorXd::Zero(b.size());
        if (bnorm == 0.0) return x;
        Index used = 0;
        double rel = 1.0;
        while (used < opt_.max_iterations) {
            solver_.setMaxIterations(opt_.max_iterations - used);
            x = solver_.solveWithGuess(b, x);
            used += std::max<Index>(solver_.iterations(), 1);
            rel = (b - A * x).norm() / bnorm;
            if (!std::isfinite(rel)) break;
            if (rel <= opt_.tol) break;
            if (solver_.info() != Eigen::Success && solver_.info() != Eigen::NoConvergence) break;
            if (solver_.iterations() == 0) break;  // no progress possible
        }
        iterations_ = std::max(iterations_, used);
        if (!(rel <= opt_.tol))
            throw SolverError(name() + " did not converge: relative residual " + format_number(rel) + " after " +
                              std::to_string(used) + " iterations (tol " + format_number(opt_.tol) +
                              ", max_iterations " + std::to_string(opt_.max_iterations) +
                              "); raise max_iterations, use a stronger preconditioner, or a direct solver");
        return x;
    }

    std::string method_;
    LinearSolverOptions opt_;
    Solver solver_;
    std::unique_ptr<PreconditionerImpl> precond_;
    Index iterations_ = 0;
};

template <>
void KrylovBackend<CgSolver>::configure() { solver_.setTolerance(opt_.tol); }
template <>
void KrylovBackend<BicgstabSolver>::configure() { solver_.setTolerance(opt_.tol); }
template <>
void KrylovBackend<GmresSolver>::configure() {
    solver_.setTolerance(opt_.tol);
    solver_.set_restart(static_cast<int>(opt_.gmres_restart));
}

}  // namespace

std::unique_ptr<Backend> make_krylov_backend(const LinearSolverOptions& opt) {
    if (opt.krylov_method == "cg") return std::make_unique<KrylovBackend<CgSolver>>("cg", opt);
    if (opt.krylov_method == "gmres") return std::make_unique<KrylovBackend<GmresSolver>>("gmres", opt);
    return std::make_unique<KrylovBackend<BicgstabSolver>>("bicgstab", opt);
}

}  // namespace myoscale::mechanics::linsolve_detail
