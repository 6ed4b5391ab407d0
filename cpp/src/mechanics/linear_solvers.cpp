// The policy layer of the linear solvers (linear_solvers.hpp): input checks,
// the matrix copy, symmetry detection, the fallback chain of "auto", reuse of
// symbolic analyses while the pattern is unchanged (Newton iterations, SPEC.md
// §8), and the backward-error check of every direct solution.
#include "myoscale/mechanics/linear_solvers.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstring>
#include <vector>

#include "linear_solvers_backends.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics {

namespace linsolve_detail {
std::string describe_unknown(Index i) {
    if (i < 0) return "an unknown position";
    return "unknown " + std::to_string(i) + " (node " + std::to_string(i / 3) + ", component " +
           std::to_string(i % 3) + " with 3 unknowns per node)";
}
}  // namespace linsolve_detail

using namespace linsolve_detail;

namespace {

enum BackendId { LLT = 0, LDLT = 1, UMF = 2, KRY = 3 };

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void require_square(const SparseMatrixCSC& A) {
    if (A.rows() != A.cols())
        throw InputError("the matrix must be square, got " + std::to_string(A.rows()) + " x " +
                         std::to_string(A.cols()));
    if (A.rows() < 1) throw InputError("the matrix must have at least one row, got 0");
    if (A.nonZeros() > INT_MAX) throw InputError("the matrix has more than 2^31 - 1 stored entries");
}

void require_finite_values(const SparseMatrixCSC& A) {
    for (Index j = 0; j < A.outerSize(); ++j)
        for (SparseMatrixCSC::InnerIterator it(A, j); it; ++it)
            if (!std::isfinite(it.value()))
                throw InputError("the matrix has a non-finite entry at (row " + std::to_string(it.row()) +
                                 ", column " + std::to_string(it.col()) + "): " + format_number(it.value()));
}

bool same_pattern(const SparseMatrixCSC& a, const SparseMatrixCSC& b) {
    if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros()) return false;
    const size_t no = static_cast<size_t>(a.outerSize() + 1), ni = static_cast<size_t>(a.nonZeros());
    return std::memcmp(a.outerIndexPtr(), b.outerIndexPtr(), no * sizeof(int)) == 0 &&
           std::memcmp(a.innerIndexPtr(), b.innerIndexPtr(), ni * sizeof(int)) == 0;
}

/// A(i, j) for a compressed CSC matrix with sorted row indices (0 if not stored).
double entry(const SparseMatrixCSC& A, Index i, Index j) {
    const int* begin = A.innerIndexPtr() + A.outerIndexPtr()[j];
    const int* end = A.innerIndexPtr() + A.outerIndexPtr()[j + 1];
    const int* it = std::lower_bound(begin, end, static_cast<int>(i));
    return (it != end && *it == i) ? A.valuePtr()[it - A.innerIndexPtr()] : 0.0;
}

/// max |A - A^T| <= tol * max |A|, without forming A^T (no allocation: the tangents are large).
bool is_symmetric(const SparseMatrixCSC& A, double tol) {
    double amax = 0.0;
    for (Index k = 0; k < A.nonZeros(); ++k) amax = std::max(amax, std::fabs(A.valuePtr()[k]));
    const double limit = tol * amax;
    for (Index j = 0; j < A.outerSize(); ++j)
        for (SparseMatrixCSC::InnerIterator it(A, j); it; ++it)
            if (it.row() != j && std::fabs(it.value() - entry(A, j, it.row())) > limit) return false;
    return true;
}

const char* advice_singular =
    "the matrix is singular to working precision: a free rigid-body mode (translation or rotation) "
    "or an unconstrained unknown? Constrain the body (Dirichlet/penalty conditions that remove every "
    "rigid-body mode) or check for nodes with no support";

/// SolverError if a column stores no entry (the backends would report only a status code).
void require_no_empty_column(const SparseMatrixCSC& A) {
    for (Index j = 0; j < A.outerSize(); ++j)
        if (!SparseMatrixCSC::InnerIterator(A, j))
            throw SolverError("column " + std::to_string(j) + " of the matrix stores no entry: it is structurally "
                              "singular at " + describe_unknown(j) + "; " + advice_singular);
}

class PolicySolver final : public LinearSolver {
public:
    PolicySolver(std::string kind, const LinearSolverOptions& opt) : kind_(std::move(kind)), opt_(opt) {
        info_.kind = kind_;
    }

    std::string name() const override { return kind_; }
    const LinearSolverInfo& info() const override { return info_; }

    void set_iterative_tolerance(double tol) override {
        if (!(tol >= opt_.tol && tol < 1.0))
            throw InputError("iterative tolerance must lie in [options.tol = " + format_number(opt_.tol) +
                             ", 1), got " + format_number(tol));
        iterative_tol_ = tol;
        for (auto& be : backends_)
            if (be && be->iterative()) be->set_tolerance(tol);
    }

    bool iterative() const override { return factorized_ && backends_[static_cast<size_t>(current_)]->iterative(); }

    void analyze(const SparseMatrixCSC& A) override {
        require_square(A);
        require_no_empty_column(A);
        require_finite_values(A);  // the values decide the symmetry and UMFPACK's strategy
        take_pattern(A);
        take_values(A);
        choose_chain();
        const auto t0 = std::chrono::steady_clock::now();
        analysis_this_call_ = 0.0;
        try {
            ensure_analyzed(chain_.front());
            // the symbolic analysis' predictions until a factorization reports the real figures
            const Backend& be = backend(chain_.front());
            if (!be.iterative() && be.predicted_factor_nnz() > 0.0) {
                info_.factor_nnz = be.predicted_factor_nnz();
                info_.factor_memory_bytes = be.predicted_memory_bytes();
                info_.factor_flops = be.flops();
            }
        } catch (const BackendFailure& f) {
            if (kind_ != "auto") give_up(f, chain_.front());
            // "auto": factorize() meets the same failure and switches backend there.
        }
        info_.analyze_seconds = seconds_since(t0);
    }

    void factorize(const SparseMatrixCSC& A) override {
        require_square(A);
        require_no_empty_column(A);
        require_finite_values(A);
        factorized_ = false;
        const auto t0 = std::chrono::steady_clock::now();
        take_pattern(A);
        take_values(A);
        choose_chain();
        info_.fallbacks = 0;
        info_.fallback_reason.clear();
        analysis_this_call_ = 0.0;
        size_t start = 0;
        if (opt_.sticky_fallback && last_ok_ >= 0) {
            auto it = std::find(chain_.begin(), chain_.end(), last_ok_);
            if (it != chain_.end()) start = static_cast<size_t>(it - chain_.begin());
        }
        factorize_from(start);
        info_.factorize_seconds = seconds_since(t0) - analysis_this_call_;
    }

    VectorXd solve(const VectorXd& b) override {
        const MatrixXd B = b;
        return solve_many(B).col(0);
    }

    MatrixXd solve_many(const MatrixXd& B) override {
        if (!factorized_) throw InputError("solve() before a successful factorize()");
        if (B.rows() != info_.n)
            throw InputError("the right-hand side must have " + std::to_string(info_.n) + " rows (one per unknown), got " +
                             std::to_string(B.rows()));
        require_all_finite("right-hand side", B);
        const auto t0 = std::chrono::steady_clock::now();
        MatrixXd X;  // info_.fallbacks counts from the last factorize(), so it is not reset here
        for (;;) {
            Backend& be = backend(current_);
            be.solve(A_, B, X);
            info_.iterations = be.last_iterations();
            if (be.iterative()) break;
            double berr = refine(be, B, X);
            info_.backward_error = berr;
            if (berr <= opt_.backward_error_tol) break;
            const std::string why = be.name() + ": solution failed the backward-error check (" + format_number(berr) +
                                    " > backward_error_tol " + format_number(opt_.backward_error_tol) + ")";
            const size_t pos = static_cast<size_t>(std::find(chain_.begin(), chain_.end(), current_) - chain_.begin());
            if (kind_ != "auto" || pos + 1 >= chain_.size())
                throw SolverError(why + "; the matrix is ill-conditioned" +
                                  (current_ == LDLT ? " or indefinite beyond what LDL^T without pivoting handles; "
                                                      "try kind='umfpack'"
                                                    : ""));
            note_fallback(why);
            factorize_from(pos + 1);
        }
        if (!X.allFinite()) throw NumericalError(backend(current_).name() + ": the solution has non-finite entries");
        record_residual(B, X);
        info_.solves += B.cols();
        info_.solve_seconds = seconds_since(t0);
        return X;
    }

    void apply_factor(const VectorXd& b, VectorXd& x) override {
        if (!factorized_) throw InputError("apply_factor() before a successful factorize()");
        if (b.size() != info_.n)
            throw InputError("the right-hand side must have " + std::to_string(info_.n) + " rows (one per unknown), got " +
                             std::to_string(b.size()));
        Backend& be = backend(current_);
        if (be.iterative()) {
            x = solve(b);
            return;
        }
        be.solve_vector(A_, b, x);
    }

private:
    // --- matrix bookkeeping -----------------------------------------------
    void take_pattern(const SparseMatrixCSC& A) {
        SparseMatrixCSC tmp;
        const SparseMatrixCSC* src = &A;
        if (!A.isCompressed()) {
            tmp = A;
            tmp.makeCompressed();
            src = &tmp;
        }
        if (have_pattern_ && same_pattern(*src, A_)) return;
        A_ = *src;
        A_.makeCompressed();
        have_pattern_ = true;
        ++stamp_;
        info_.n = A_.rows();
        info_.nnz = A_.nonZeros();
    }

    void take_values(const SparseMatrixCSC& A) {
        if (A.isCompressed()) {
            std::copy(A.valuePtr(), A.valuePtr() + A.nonZeros(), A_.valuePtr());
        } else {
            SparseMatrixCSC tmp = A;
            tmp.makeCompressed();
            std::copy(tmp.valuePtr(), tmp.valuePtr() + tmp.nonZeros(), A_.valuePtr());
        }
        const Index n = A_.rows();
        col_max_ = VectorXd::Zero(n);
        VectorXd row_sum = VectorXd::Zero(n);
        for (Index j = 0; j < n; ++j)
            for (SparseMatrixCSC::InnerIterator it(A_, j); it; ++it) {
                col_max_[j] = std::max(col_max_[j], std::fabs(it.value()));
                row_sum[it.row()] += std::fabs(it.value());
            }
        norm_inf_ = row_sum.maxCoeff();
    }

    void choose_chain() {
        bool sym;
        if (opt_.symmetry == "symmetric")
            sym = true;
        else if (opt_.symmetry == "general")
            sym = false;
        else
            sym = is_symmetric(A_, opt_.symmetry_tol);
        info_.symmetric = sym;
        if ((kind_ == "cholmod" || kind_ == "ldlt") && !sym)
            throw InputError("kind='" + kind_ +
                             "' needs a symmetric matrix (it reads the lower triangle only), but A is not "
                             "symmetric (|A - A^T| > symmetry_tol * max|A|); use kind='umfpack' or 'auto'");
        if (kind_ == "cholmod") chain_ = {LLT};
        else if (kind_ == "ldlt") chain_ = {LDLT};
        else if (kind_ == "umfpack") chain_ = {UMF};
        else if (kind_ == "krylov") chain_ = {KRY};
        else if (!sym) chain_ = {UMF};
        else chain_ = opt_.indefinite_fallback == "ldlt" ? std::vector<int>{LLT, LDLT, UMF} : std::vector<int>{LLT, UMF};
    }

    // --- backends -----------------------------------------------------------
    Backend& backend(int id) {
        auto& slot = backends_[static_cast<size_t>(id)];
        if (!slot) {
            switch (id) {
                case LLT: slot = make_cholmod_backend(true, opt_); break;
                case LDLT: slot = make_cholmod_backend(false, opt_); break;
                case UMF: slot = make_umfpack_backend(opt_); break;
                default: slot = make_krylov_backend(opt_); break;
            }
            if (iterative_tol_ > 0.0) slot->set_tolerance(iterative_tol_);
        }
        return *slot;
    }

    void ensure_analyzed(int id) {
        Backend& be = backend(id);
        if (be.analyzed_stamp == stamp_) return;
        const auto t0 = std::chrono::steady_clock::now();
        be.analyzed_stamp = -1;
        be.analyze(A_);
        be.analyzed_stamp = stamp_;
        ++info_.analyses;
        analysis_this_call_ += seconds_since(t0);
        info_.analyze_seconds = analysis_this_call_;
    }

    /// "auto" only: a direct factor predicted above max_factor_nnz counts as out of memory.
    void check_predicted_size(int id) {
        Backend& be = backend(id);
        if (kind_ == "auto" && opt_.max_factor_nnz > 0.0 && !be.iterative() &&
            be.predicted_factor_nnz() > opt_.max_factor_nnz)
            throw BackendFailure(Failure::TooLarge, be.name() + ": predicted factor nonzeros " +
                                                        format_number(be.predicted_factor_nnz()) +
                                                        " exceed max_factor_nnz " + format_number(opt_.max_factor_nnz));
    }

    /// A direct factor whose predicted size (symbolic analysis) exceeds the memory budget is refused
    /// before the numeric factorization allocates it ("auto" then switches to Krylov).
    void check_predicted_memory(int id) {
        Backend& be = backend(id);
        const double bytes = be.predicted_memory_bytes();
        const double budget = memory_budget_bytes();
        if (!be.iterative() && bytes > budget)
            throw BackendFailure(Failure::OverBudget,
                                 be.name() + ": the factor needs about " + format_bytes(bytes) +
                                     " (predicted by the symbolic analysis: " +
                                     format_number(be.predicted_factor_nnz()) +
                                     " nonzeros), above the memory budget of " + format_bytes(budget));
    }

    /// Try the chain from position `start`; on success current_ holds the factor.
    void factorize_from(size_t start) {
        for (size_t pos = start; pos < chain_.size(); ++pos) {
            const int id = chain_[pos];
            try {
                ensure_analyzed(id);
                check_predicted_size(id);
                check_predicted_memory(id);
                backend(id).factorize(A_, col_max_);
                succeed(id);
                return;
            } catch (const BackendFailure& f) {
                const bool last = pos + 1 >= chain_.size();
                const bool memory = f.kind == Failure::OutOfMemory || f.kind == Failure::TooLarge ||
                                    f.kind == Failure::OverBudget;
                if (kind_ == "auto" && memory && id != KRY) {
                    note_fallback(f.what());
                    chain_ = {KRY};
                    pos = static_cast<size_t>(-1);  // restart the loop at the Krylov backend
                    continue;
                }
                // A tiny pivot in LL^T of a (semi)definite matrix is a reliable sign of singularity.
                const bool singular_spd = id == LLT && f.kind == Failure::TinyPivot;
                if (kind_ != "auto" || last || singular_spd) give_up(f, id);
                note_fallback(f.what());
            }
        }
    }

    void succeed(int id) {
        Backend& be = backend(id);
        current_ = id;
        last_ok_ = id;
        factorized_ = true;
        ++info_.factorizations;
        info_.backend = be.name();
        info_.ordering = be.ordering();
        info_.factor_nnz = be.factor_nnz();
        info_.factor_memory_bytes = be.memory_bytes();
        info_.factor_flops = be.flops();
        const PivotReport p = be.pivots();
        info_.min_pivot_ratio = p.min_ratio;
        info_.min_pivot_index = p.index;
    }

    void note_fallback(const std::string& why) {
        ++info_.fallbacks;
        ++info_.total_fallbacks;
        info_.fallback_reason = info_.fallback_reason.empty() ? why : info_.fallback_reason + "; " + why;
    }

    [[noreturn]] void give_up(const BackendFailure& f, int id) {
        const std::string prefix = info_.fallback_reason.empty() ? "" : "after " + info_.fallback_reason + ": ";
        switch (f.kind) {
            case Failure::ZeroPivot:
            case Failure::TinyPivot:
                if (id == LDLT)
                    throw SolverError(prefix + f.what() +
                                      "; either the matrix is singular (" + advice_singular +
                                      ") or it is indefinite in a way LDL^T without pivoting cannot factor: "
                                      "try kind='umfpack' or 'auto'");
                throw SolverError(prefix + f.what() + "; " + advice_singular);
            case Failure::NotPositiveDefinite:
                throw SolverError(prefix + f.what() +
                                  "; kind='cholmod' needs a symmetric positive definite matrix: use kind='auto' "
                                  "(falls back to LDL^T / UMFPACK) or 'umfpack'");
            case Failure::OverBudget:
                throw MemoryBudgetError(prefix + f.what() +
                                        "; options: kind='krylov' (no factor; slow near incompressibility), "
                                        "a coarser model, or a larger budget (myoscale.set_memory_budget)");
            case Failure::OutOfMemory:
            case Failure::TooLarge:
                throw SolverError(prefix + f.what() + "; use kind='krylov' (or 'auto', which switches to it)");
            default:
                throw SolverError(prefix + f.what());
        }
    }

    // --- solution checks ---------------------------------------------------------
    /// Normwise backward error, max over columns.
    double backward_error(const MatrixXd& B, const MatrixXd& X, MatrixXd& R) const {
        R = B - A_ * X;
        double worst = 0.0;
        for (Index j = 0; j < B.cols(); ++j) {
            const double denom = norm_inf_ * X.col(j).lpNorm<Eigen::Infinity>() + B.col(j).lpNorm<Eigen::Infinity>();
            const double r = R.col(j).lpNorm<Eigen::Infinity>();
            const double e = denom > 0.0 ? r / denom : (r == 0.0 ? 0.0 : INFINITY);
            worst = std::isfinite(e) ? std::max(worst, e) : INFINITY;
        }
        return worst;
    }

    /// Iterative refinement x += A^{-1}(b - A x) while the backward error is above tolerance.
    double refine(Backend& be, const MatrixXd& B, MatrixXd& X) {
        MatrixXd R, dX;
        double berr = backward_error(B, X, R);
        for (int step = 0; step < opt_.refinement_steps && !(berr <= opt_.backward_error_tol) && std::isfinite(berr);
             ++step) {
            be.solve(A_, R, dX);
            X += dX;
            berr = backward_error(B, X, R);
        }
        return std::isnan(berr) ? INFINITY : berr;
    }

    void record_residual(const MatrixXd& B, const MatrixXd& X) {
        const MatrixXd R = B - A_ * X;
        double worst = 0.0;
        for (Index j = 0; j < B.cols(); ++j) {
            const double bn = B.col(j).norm();
            worst = std::max(worst, bn > 0.0 ? R.col(j).norm() / bn : R.col(j).norm());
        }
        info_.residual = worst;
        if (backend(current_).iterative()) {
            MatrixXd R2;
            info_.backward_error = backward_error(B, X, R2);
        }
    }

    std::string kind_;
    LinearSolverOptions opt_;
    LinearSolverInfo info_;
    SparseMatrixCSC A_;
    VectorXd col_max_;
    double norm_inf_ = 0.0;
    bool have_pattern_ = false;
    bool factorized_ = false;
    Index stamp_ = 0;
    std::vector<int> chain_;
    std::array<std::unique_ptr<Backend>, 4> backends_;
    int current_ = -1;
    double iterative_tol_ = 0.0;  ///< set_iterative_tolerance() (0: options.tol)
    int last_ok_ = -1;
    double analysis_this_call_ = 0.0;
};

}  // namespace

void validate(const LinearSolverOptions& o) {
    auto one_of = [](const char* name, const std::string& v, std::initializer_list<const char*> opts) {
        std::string list;
        for (const char* s : opts) {
            if (v == s) return;
            list += std::string(list.empty() ? "" : ", ") + "'" + s + "'";
        }
        throw InputError(std::string(name) + " must be one of " + list + "; got '" + v + "'");
    };
    one_of("symmetry", o.symmetry, {"detect", "symmetric", "general"});
    one_of("krylov_method", o.krylov_method, {"cg", "bicgstab", "gmres"});
    one_of("preconditioner", o.preconditioner, {"ilut", "ic", "jacobi", "none"});
    one_of("ordering", o.ordering, {"default", "amd", "metis", "nesdis"});
    one_of("indefinite_fallback", o.indefinite_fallback, {"umfpack", "ldlt"});
    one_of("apply_precision", o.apply_precision, {"double", "single"});
    require_nonnegative("symmetry_tol", o.symmetry_tol);
    require_nonnegative("pivot_tol", o.pivot_tol);
    require_positive("backward_error_tol", o.backward_error_tol);
    if (o.refinement_steps < 0 || o.refinement_steps > 100)
        throw InputError("refinement_steps must lie in [0, 100], got " + std::to_string(o.refinement_steps));
    require_nonnegative("max_factor_nnz", o.max_factor_nnz);
    require_positive("tol", o.tol);
    require_at_least("max_iterations", o.max_iterations, 1);
    require_at_least("gmres_restart", o.gmres_restart, 1);
    require_nonnegative("ilut_drop_tol", o.ilut_drop_tol);
    require_at_least("ilut_fill_factor", o.ilut_fill_factor, 1);
}

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& kind, const LinearSolverOptions& options) {
    if (kind != "auto" && kind != "cholmod" && kind != "ldlt" && kind != "umfpack" && kind != "krylov")
        throw InputError("kind must be one of 'auto', 'cholmod', 'ldlt', 'umfpack', 'krylov'; got '" + kind + "'");
    validate(options);
    return std::make_unique<PolicySolver>(kind, options);
}

SparseMatrixCSC csc_from_csr(Index n_rows, Index n_cols, const std::int64_t* indptr, const std::int64_t* indices,
                             const double* data) {
    require_at_least("number of rows", n_rows, 0);
    require_at_least("number of columns", n_cols, 0);
    if (n_rows > INT_MAX || n_cols > INT_MAX) throw InputError("the matrix has more than 2^31 - 1 rows or columns");
    if (indptr[0] != 0) throw InputError("indptr[0] must be 0, got " + std::to_string(indptr[0]));
    const std::int64_t nnz = indptr[n_rows];
    if (nnz > INT_MAX) throw InputError("the matrix has more than 2^31 - 1 stored entries");
    // Count entries per column, then scatter (a transpose of CSR = CSC of the same matrix).
    SparseMatrixCSC A(n_rows, n_cols);
    for (Index i = 0; i < n_rows; ++i)
        if (indptr[i + 1] < indptr[i])
            throw InputError("indptr must be non-decreasing: indptr[" + std::to_string(i + 1) + "] = " +
                             std::to_string(indptr[i + 1]) + " < indptr[" + std::to_string(i) + "] = " +
                             std::to_string(indptr[i]));
    std::vector<int> count(static_cast<size_t>(n_cols) + 1, 0);
    for (Index i = 0; i < n_rows; ++i) {
        for (std::int64_t k = indptr[i]; k < indptr[i + 1]; ++k) {
            const std::int64_t j = indices[k];
            if (j < 0 || j >= n_cols)
                throw InputError("column index " + std::to_string(j) + " of row " + std::to_string(i) +
                                 " is out of range [0, " + std::to_string(n_cols) + ")");
            if (k > indptr[i] && j <= indices[k - 1])
                throw InputError("column indices of row " + std::to_string(i) +
                                 " must be sorted without duplicates (call A.sum_duplicates() first)");
            if (!std::isfinite(data[k]))
                throw InputError("the matrix has a non-finite entry at (row " + std::to_string(i) + ", column " +
                                 std::to_string(j) + "): " + format_number(data[k]));
            ++count[static_cast<size_t>(j) + 1];
        }
    }
    A.resizeNonZeros(static_cast<Index>(nnz));
    int* outer = A.outerIndexPtr();
    for (Index j = 0; j < n_cols; ++j) outer[j + 1] = outer[j] + count[static_cast<size_t>(j) + 1];
    std::vector<int> next(outer, outer + n_cols);
    for (Index i = 0; i < n_rows; ++i)
        for (std::int64_t k = indptr[i]; k < indptr[i + 1]; ++k) {
            const int pos = next[static_cast<size_t>(indices[k])]++;
            A.innerIndexPtr()[pos] = static_cast<int>(i);
            A.valuePtr()[pos] = data[k];
        }
    return A;
}

}  // namespace myoscale::mechanics
