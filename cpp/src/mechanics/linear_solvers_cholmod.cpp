// CHOLMOD backends: supernodal LL^T (SPD) and simplicial LDL^T (symmetric
// indefinite, no pivoting). SPEC.md §8 (Newton step). The matrix is viewed, not
// copied: CHOLMOD reads the lower triangle (stype = -1) of the full CSC matrix.
#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "linear_solvers_backends.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics::linsolve_detail {

namespace {

/// One cholmod_common per solver (CHOLMOD's workspace and statistics); RAII.
class CholmodCommon {
public:
    CholmodCommon() {
        cholmod_start(&c_);
        c_.print = 0;                 // no printing: failures surface through status
        c_.error_handler = nullptr;
    }
    ~CholmodCommon() { cholmod_finish(&c_); }
    CholmodCommon(const CholmodCommon&) = delete;
    CholmodCommon& operator=(const CholmodCommon&) = delete;
    cholmod_common* get() { return &c_; }

private:
    cholmod_common c_;
};

struct FactorDeleter {
    cholmod_common* c;
    void operator()(cholmod_factor* L) const { cholmod_free_factor(&L, c); }
};
struct DenseDeleter {
    cholmod_common* c;
    void operator()(cholmod_dense* X) const { cholmod_free_dense(&X, c); }
};
using FactorPtr = std::unique_ptr<cholmod_factor, FactorDeleter>;
using DensePtr = std::unique_ptr<cholmod_dense, DenseDeleter>;

/// A view of the lower triangle of A (no copy; CHOLMOD does not write to it).
cholmod_sparse lower_view(const SparseMatrixCSC& A) {
    cholmod_sparse s{};
    s.nrow = static_cast<size_t>(A.rows());
    s.ncol = static_cast<size_t>(A.cols());
    s.nzmax = static_cast<size_t>(A.nonZeros());
    s.p = const_cast<int*>(A.outerIndexPtr());
    s.i = const_cast<int*>(A.innerIndexPtr());
    s.nz = nullptr;
    s.x = const_cast<double*>(A.valuePtr());
    s.z = nullptr;
    s.stype = -1;
    s.itype = CHOLMOD_INT;
    s.xtype = CHOLMOD_REAL;
    s.dtype = CHOLMOD_DOUBLE;
    s.sorted = 1;
    s.packed = 1;
    return s;
}

cholmod_dense dense_view(const MatrixXd& B) {
    cholmod_dense d{};
    d.nrow = static_cast<size_t>(B.rows());
    d.ncol = static_cast<size_t>(B.cols());
    d.nzmax = static_cast<size_t>(B.size());
    d.d = static_cast<size_t>(B.rows());
    d.x = const_cast<double*>(B.data());
    d.z = nullptr;
    d.xtype = CHOLMOD_REAL;
    d.dtype = CHOLMOD_DOUBLE;
    return d;
}

cholmod_dense vector_view(const VectorXd& b) {
    cholmod_dense d{};
    d.nrow = d.nzmax = d.d = static_cast<size_t>(b.size());
    d.ncol = 1;
    d.x = const_cast<double*>(b.data());
    d.xtype = CHOLMOD_REAL;
    d.dtype = CHOLMOD_DOUBLE;
    return d;
}

class CholmodBackend final : public Backend {
public:
    CholmodBackend(bool llt, const LinearSolverOptions& opt)
        : llt_(llt), opt_(opt), L_(nullptr, FactorDeleter{common_.get()}) {
        cholmod_common* c = common_.get();
        c->supernodal = llt_ ? CHOLMOD_SUPERNODAL : CHOLMOD_SIMPLICIAL;
        c->final_ll = llt_ ? 1 : 0;  // keep LDL^T as LDL^T (D may be negative)
        single_ = opt_.apply_precision == "single";
        if (opt_.ordering != "default") {
            c->nmethods = 1;
            c->method[0].ordering = opt_.ordering == "amd"     ? CHOLMOD_AMD
                                    : opt_.ordering == "metis" ? CHOLMOD_METIS
                                                               : CHOLMOD_NESDIS;
            c->postorder = 1;
        }
    }

    std::string name() const override { return llt_ ? "cholmod_supernodal_llt" : "cholmod_simplicial_ldlt"; }

    void analyze(const SparseMatrixCSC& A) override {
        cholmod_common* c = common_.get();
        L_.reset();
        cholmod_sparse s = lower_view(A);
        cholmod_factor* L = cholmod_analyze(&s, c);
        check_status("analysis");
        if (!L) throw BackendFailure(Failure::Other, name() + ": analysis failed");
        L_.reset(L);
        predicted_ = c->lnz;
        // values (supernodal: xsize reals incl. the dense supernode blocks; simplicial: lnz
        // values and row indices) plus the column structure
        predicted_bytes_ = L->is_super ? 8.0 * static_cast<double>(L->xsize) + 4.0 * static_cast<double>(L->ssize)
                                       : 12.0 * c->lnz;
        if (L->is_super && single_) predicted_bytes_ += 4.0 * static_cast<double>(L->xsize);  // solve_single's copy
        predicted_bytes_ += 16.0 * static_cast<double>(A.rows());
        numeric_ok_ = false;
    }

    double predicted_memory_bytes() const override { return predicted_bytes_; }

    double predicted_factor_nnz() const override { return predicted_; }

    void factorize(const SparseMatrixCSC& A, const VectorXd& col_max) override {
        cholmod_common* c = common_.get();
        numeric_ok_ = false;
        cholmod_sparse s = lower_view(A);
        lf_ok_ = false;
        cholmod_factorize(&s, L_.get(), c);
        if (c->status == CHOLMOD_NOT_POSDEF) {
            const Index k = static_cast<Index>(L_->minor);
            const Index orig = original_index(k);
            if (llt_)
                throw BackendFailure(Failure::NotPositiveDefinite,
                                     name() + ": matrix is not positive definite (pivot <= 0 at " +
                                         describe_unknown(orig) + ")",
                                     orig, 0.0);
            throw BackendFailure(Failure::ZeroPivot,
                                 name() + ": zero pivot at " + describe_unknown(orig), orig, 0.0);
        }
        check_status("factorization");
        compute_pivots(col_max);
        if (!(pivots_.min_ratio >= opt_.pivot_tol))
            throw BackendFailure(Failure::TinyPivot,
                                 name() + ": tiny pivot " + format_number(pivots_.min_ratio) +
                                     " (relative to its column) at " + describe_unknown(pivots_.index),
                                 pivots_.index, pivots_.min_ratio);
        numeric_ok_ = true;
    }

    void solve(const SparseMatrixCSC&, const MatrixXd& B, MatrixXd& X) override {
        cholmod_common* c = common_.get();
        cholmod_dense bv = dense_view(B);
        DensePtr x(cholmod_solve(CHOLMOD_A, L_.get(), &bv, c), DenseDeleter{c});
        check_status("solve");
        if (!x) throw BackendFailure(Failure::Other, name() + ": solve failed");
        X.resize(B.rows(), B.cols());
        const double* xp = static_cast<const double*>(x->x);
        for (Index j = 0; j < B.cols(); ++j)
            for (Index i = 0; i < B.rows(); ++i) X(i, j) = xp[i + j * static_cast<Index>(x->d)];
    }

    /// cholmod_solve2 with the solution and workspace kept between calls (no allocation per
    /// preconditioner application); options.apply_precision = "single": solve_single.
    void solve_vector(const SparseMatrixCSC&, const VectorXd& b, VectorXd& x) override {
        if (single_ && L_->is_super && L_->is_ll) {
            solve_single(b, x);
            return;
        }
        cholmod_common* c = common_.get();
        cholmod_dense bv = vector_view(b);
        const int ok = cholmod_solve2(CHOLMOD_A, L_.get(), &bv, nullptr, &x_, nullptr, &y_, &e_, c);
        check_status("solve");
        if (!ok || !x_) throw BackendFailure(Failure::Other, name() + ": solve failed");
        x.resize(b.size());
        std::copy_n(static_cast<const double*>(x_->x), b.size(), x.data());
    }

    /// x = P^T L^-T L^-1 P b with a float32 copy of the supernodal L (made here after each
    /// factorization): per supernode the dense diagonal block's triangular solve in double and the
    /// off-diagonal block's product in float (Eigen's sgemv on the float-rounded block vector; the
    /// solution vector stays double; with double block vectors the GMRES iteration counts were
    /// double's, but the per-column kernel was slower than CHOLMOD's double solve) (CHOLMOD's layout: columns super[s]..super[s+1]-1, rows
    /// s[pi[s]..pi[s+1]), values x[px[s]..] column-major with leading dimension nsrow).
    void solve_single(const VectorXd& b, VectorXd& x) {
        using ColF = Eigen::Map<const Eigen::VectorXf>;
        using MapF = Eigen::Map<const Eigen::MatrixXf, 0, Eigen::OuterStride<>>;
        const cholmod_factor* L = L_.get();
        if (!lf_ok_) {
            const double* Lx = static_cast<const double*>(L->x);
            lf_.resize(L->xsize);
            std::transform(Lx, Lx + L->xsize, lf_.begin(), [](double v) { return static_cast<float>(v); });
            lf_ok_ = true;
        }
        const Index n = static_cast<Index>(L->n);
        const int* perm = static_cast<const int*>(L->Perm);
        const int* super = static_cast<const int*>(L->super);
        const int* pi = static_cast<const int*>(L->pi);
        const int* px = static_cast<const int*>(L->px);
        const int* Ls = static_cast<const int*>(L->s);
        y_d_.resize(n);
        ef_.resize(static_cast<Index>(L->maxesize));
        xf_.resize(n);  // >= the widest supernode
        double* y = y_d_.data();
        for (Index k = 0; k < n; ++k) y[k] = b[perm ? perm[k] : k];
        const Index ns = static_cast<Index>(L->nsuper);
        for (Index s = 0; s < ns; ++s) {  // L y = P b
            const Index k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s], ne = nsrow - nscol;
            const float* B = lf_.data() + px[s];
            double* x1 = y + k1;
            for (Index j = 0; j < nscol; ++j) {  // the diagonal block, column by column
                const float* c = B + j * nsrow;
                const double xj = x1[j] /= static_cast<double>(c[j]);
                const Index m = nscol - j - 1;
                Eigen::Map<VectorXd>(x1 + j + 1, m) -= ColF(c + j + 1, m).cast<double>() * xj;
            }
            if (ne > 0) {  // the off-diagonal product in float (sgemv), subtracted in double
                auto xf = xf_.head(nscol);
                xf = Eigen::Map<const VectorXd>(x1, nscol).cast<float>();
                auto ef = ef_.head(ne);
                ef.noalias() = MapF(B + nscol, ne, nscol, Eigen::OuterStride<>(nsrow)) * xf;
                const int* rows = Ls + pi[s] + nscol;
                for (Index i = 0; i < ne; ++i) y[rows[i]] -= static_cast<double>(ef[i]);
            }
        }
        for (Index s = ns - 1; s >= 0; --s) {  // L^T z = y
            const Index k1 = super[s], nscol = super[s + 1] - k1, nsrow = pi[s + 1] - pi[s], ne = nsrow - nscol;
            const float* B = lf_.data() + px[s];
            double* x1 = y + k1;
            if (ne > 0) {
                const int* rows = Ls + pi[s] + nscol;
                auto ef = ef_.head(ne);
                for (Index i = 0; i < ne; ++i) ef[i] = static_cast<float>(y[rows[i]]);
                auto xf = xf_.head(nscol);
                xf.noalias() = MapF(B + nscol, ne, nscol, Eigen::OuterStride<>(nsrow)).transpose() * ef;
                Eigen::Map<VectorXd>(x1, nscol) -= xf.cast<double>();
            }
            for (Index j = nscol - 1; j >= 0; --j) {  // the diagonal block transposed
                const float* c = B + j * nsrow;
                const Index m = nscol - j - 1;
                const double acc = ColF(c + j + 1, m).cast<double>().dot(Eigen::Map<const VectorXd>(x1 + j + 1, m));
                x1[j] = (x1[j] - acc) / static_cast<double>(c[j]);
            }
        }
        x.resize(n);
        for (Index k = 0; k < n; ++k) x[perm ? perm[k] : k] = y[k];
    }

    ~CholmodBackend() override {
        cholmod_common* c = common_.get();
        for (cholmod_dense** w : {&x_, &y_, &e_})
            if (*w) cholmod_free_dense(w, c);
    }
    CholmodBackend(const CholmodBackend&) = delete;
    CholmodBackend& operator=(const CholmodBackend&) = delete;

    double factor_nnz() const override { return common_c()->lnz; }
    double memory_bytes() const override { return static_cast<double>(common_c()->memory_usage); }
    PivotReport pivots() const override { return pivots_; }
    double flops() const override { return common_c()->fl; }
    std::string ordering() const override {
        if (!L_) return "";
        switch (L_->ordering) {
            case CHOLMOD_NATURAL: return "natural";
            case CHOLMOD_GIVEN: return "given";
            case CHOLMOD_AMD: return "amd";
            case CHOLMOD_METIS: return "metis";
            case CHOLMOD_NESDIS: return "nesdis";
            case CHOLMOD_COLAMD: return "colamd";
            case CHOLMOD_POSTORDERED: return "postordered";
            default: return "unknown";
        }
    }

private:
    const cholmod_common* common_c() const { return const_cast<CholmodCommon&>(common_).get(); }

    Index original_index(Index k) const {
        if (!L_ || k < 0 || k >= static_cast<Index>(L_->n)) return -1;
        const int* perm = static_cast<const int*>(L_->Perm);
        return perm ? perm[k] : k;
    }

    void check_status(const char* what) {
        const int st = common_.get()->status;
        if (st == CHOLMOD_OUT_OF_MEMORY)
            throw BackendFailure(Failure::OutOfMemory, name() + ": out of memory during " + what);
        if (st == CHOLMOD_TOO_LARGE)
            throw BackendFailure(Failure::TooLarge, name() + ": factor too large for 32-bit indices (" + what + ")");
        if (st < 0)
            throw BackendFailure(Failure::Other, name() + ": CHOLMOD error " + std::to_string(st) + " during " + what);
    }

    /// Pivot d_k = L_kk^2 (LL^T) or D_kk (LDL^T), relative to max|A_:,p(k)|.
    void compute_pivots(const VectorXd& col_max) {
        pivots_ = PivotReport{std::numeric_limits<double>::infinity(), -1};
        const cholmod_factor* L = L_.get();
        const double* Lx = static_cast<const double*>(L->x);
        auto visit = [&](Index k, double lkk) {
            const double d = L->is_ll ? lkk * lkk : std::fabs(lkk);
            const Index orig = original_index(k);
            const double scale = col_max[orig] > 0.0 ? col_max[orig] : 1.0;
            const double r = std::isfinite(d) ? d / scale : 0.0;
            if (!(r >= pivots_.min_ratio)) pivots_ = PivotReport{r, orig};
        };
        if (L->is_super) {
            const int* super = static_cast<const int*>(L->super);
            const int* pi = static_cast<const int*>(L->pi);
            const int* px = static_cast<const int*>(L->px);
            for (size_t s = 0; s < L->nsuper; ++s) {
                const Index k1 = super[s], k2 = super[s + 1];
                const Index nsrow = pi[s + 1] - pi[s];
                for (Index j = k1; j < k2; ++j) visit(j, Lx[px[s] + (j - k1) + (j - k1) * nsrow]);
            }
        } else {
            const int* Lp = static_cast<const int*>(L->p);
            for (Index j = 0; j < static_cast<Index>(L->n); ++j) visit(j, Lx[Lp[j]]);
        }
    }

    bool llt_;
    LinearSolverOptions opt_;
    CholmodCommon common_;
    FactorPtr L_;
    double predicted_bytes_ = 0.0;
    double predicted_ = 0.0;
    bool numeric_ok_ = false;
    PivotReport pivots_;
    bool single_ = false;              ///< options.apply_precision == "single"
    bool lf_ok_ = false;               ///< lf_ holds the current factor
    std::vector<float> lf_;            ///< the float32 copy of L->x (solve_single)
    VectorXd y_d_;               ///< solve_single's solution vector (double)
    Eigen::VectorXf ef_, xf_;    ///< its float work vectors of the off-diagonal products
    cholmod_dense* x_ = nullptr;  ///< solve_vector's solution and workspace (cholmod_solve2)
    cholmod_dense* y_ = nullptr;
    cholmod_dense* e_ = nullptr;
};

}  // namespace

std::unique_ptr<Backend> make_cholmod_backend(bool supernodal_llt, const LinearSolverOptions& opt) {
    return std::make_unique<CholmodBackend>(supernodal_llt, opt);
}

}  // namespace myoscale::mechanics::linsolve_detail
