// UMFPACK backend: sparse LU with partial pivoting and row scaling, for
// non-symmetric tangents (SPEC.md §8) and as the last direct fallback for
// symmetric indefinite ones. The symbolic analysis is kept across numeric
// factorizations with the same pattern.
#include <umfpack.h>

#include <cmath>
#include <limits>
#include <vector>

#include "linear_solvers_backends.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics::linsolve_detail {

namespace {

/// Owner of an UMFPACK symbolic or numeric object (freed by the matching routine).
template <void (*Free)(void**)>
class UmfHandle {
public:
    UmfHandle() = default;
    ~UmfHandle() { reset(); }
    UmfHandle(const UmfHandle&) = delete;
    UmfHandle& operator=(const UmfHandle&) = delete;
    void reset() {
        if (p_) Free(&p_);
        p_ = nullptr;
    }
    void** out() {
        reset();
        return &p_;
    }
    void* get() const { return p_; }

private:
    void* p_ = nullptr;
};
using Symbolic = UmfHandle<umfpack_di_free_symbolic>;
using Numeric = UmfHandle<umfpack_di_free_numeric>;

class UmfpackBackend final : public Backend {
public:
    explicit UmfpackBackend(const LinearSolverOptions& opt) : opt_(opt) {
        umfpack_di_defaults(control_);
        control_[UMFPACK_PRL] = 0;  // no printing
        // UMFPACK's own default is AMD/COLAMD; on 3D tangents METIS cuts the LU fill by ~20 %
        // (measured: active-muscle block, 8,232 unknowns, 17.4e6 -> 13.6e6 nonzeros), so
        // "default" lets UMFPACK choose like CHOLMOD does (AMD, then METIS when the fill is high).
        control_[UMFPACK_ORDERING] = opt.ordering == "amd"     ? UMFPACK_ORDERING_AMD
                                     : opt.ordering == "metis" ? UMFPACK_ORDERING_METIS
                                                               : UMFPACK_ORDERING_CHOLMOD;
        for (double& v : info_) v = 0.0;
    }

    std::string name() const override { return "umfpack_lu"; }

    void analyze(const SparseMatrixCSC& A) override {
        numeric_.reset();
        const int n = static_cast<int>(A.rows());
        const int st = umfpack_di_symbolic(n, n, A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(),
                                           symbolic_.out(), control_, info_);
        check_status(st, "symbolic analysis");
        predicted_ = info_[UMFPACK_LNZ_ESTIMATE] + info_[UMFPACK_UNZ_ESTIMATE];
    }

    double predicted_memory_bytes() const override {
        return info_[UMFPACK_PEAK_MEMORY_ESTIMATE] * info_[UMFPACK_SIZE_OF_UNIT];
    }

    double predicted_factor_nnz() const override { return predicted_; }

    void factorize(const SparseMatrixCSC& A, const VectorXd& /*col_max*/) override {
        const int st = umfpack_di_numeric(A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(), symbolic_.get(),
                                          numeric_.out(), control_, info_);
        const bool exactly_singular = (st == UMFPACK_WARNING_singular_matrix);
        if (!exactly_singular) check_status(st, "numeric factorization");
        compute_pivots(A);
        if (exactly_singular || !(pivots_.min_ratio >= opt_.pivot_tol))
            throw BackendFailure(exactly_singular ? Failure::ZeroPivot : Failure::TinyPivot,
                                 name() + ": " + (exactly_singular ? "zero" : "tiny") + " pivot " +
                                     format_number(pivots_.min_ratio) + " (relative to its scaled column) at " +
                                     describe_unknown(pivots_.index),
                                 pivots_.index, pivots_.min_ratio);
    }

    void solve(const SparseMatrixCSC& A, const MatrixXd& B, MatrixXd& X) override {
        X.resize(B.rows(), B.cols());
        for (Index j = 0; j < B.cols(); ++j) {
            const int st = umfpack_di_solve(UMFPACK_A, A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr(),
                                            X.col(j).data(), B.col(j).data(), numeric_.get(), control_, info_);
            if (st == UMFPACK_WARNING_singular_matrix)
                throw BackendFailure(Failure::ZeroPivot, name() + ": solve met a zero pivot");
            check_status(st, "solve");
        }
    }

    double factor_nnz() const override { return info_[UMFPACK_LNZ] + info_[UMFPACK_UNZ]; }
    double memory_bytes() const override { return info_[UMFPACK_PEAK_MEMORY] * info_[UMFPACK_SIZE_OF_UNIT]; }
    PivotReport pivots() const override { return pivots_; }
    double flops() const override { return info_[UMFPACK_FLOPS]; }
    std::string ordering() const override {
        const double o = info_[UMFPACK_ORDERING_USED];
        return o == UMFPACK_ORDERING_AMD ? "amd/colamd" : o == UMFPACK_ORDERING_METIS ? "metis"
               : o == UMFPACK_ORDERING_CHOLMOD ? "cholmod" : "other";
    }

private:
    void check_status(int st, const char* what) {
        if (st == UMFPACK_OK) return;
        if (st == UMFPACK_ERROR_out_of_memory)
            throw BackendFailure(Failure::OutOfMemory, name() + ": out of memory during " + what);
        throw BackendFailure(Failure::Other, name() + ": UMFPACK status " + std::to_string(st) + " during " + what);
    }

    /// |U_kk| relative to the largest entry of column Q(k) of the row-scaled matrix R A
    /// (UMFPACK factors P R A Q = L U).
    void compute_pivots(const SparseMatrixCSC& A) {
        const Index n = A.rows();
        std::vector<double> dx(n), rs(n);
        std::vector<int> q(n);
        int do_recip = 0;
        const int st = umfpack_di_get_numeric(nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                                              q.data(), dx.data(), &do_recip, rs.data(), numeric_.get());
        check_status(st, "pivot extraction");
        pivots_ = PivotReport{std::numeric_limits<double>::infinity(), -1};
        for (Index k = 0; k < n; ++k) {
            const Index col = q[k];
            double cmax = 0.0;
            for (SparseMatrixCSC::InnerIterator it(A, col); it; ++it) {
                const double r = do_recip ? rs[it.row()] : 1.0 / rs[it.row()];
                cmax = std::max(cmax, std::fabs(it.value()) * r);
            }
            const double ratio = cmax > 0.0 && std::isfinite(dx[k]) ? std::fabs(dx[k]) / cmax : 0.0;
            if (!(ratio >= pivots_.min_ratio)) pivots_ = PivotReport{ratio, col};
        }
    }

    LinearSolverOptions opt_;
    double control_[UMFPACK_CONTROL];
    double info_[UMFPACK_INFO];
    Symbolic symbolic_;
    Numeric numeric_;
    double predicted_ = 0.0;
    PivotReport pivots_;
};

}  // namespace

std::unique_ptr<Backend> make_umfpack_backend(const LinearSolverOptions& opt) {
    return std::make_unique<UmfpackBackend>(opt);
}

}  // namespace myoscale::mechanics::linsolve_detail
