// Right-preconditioned GMRES and the projected factor; see newton_krylov.hpp.
#include "myoscale/mechanics/newton_krylov.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"

namespace myoscale::mechanics {

namespace {
constexpr Index kBlockNonzeros = 1 << 18;  ///< nonzeros per column block of BlockSpmv (at least)
constexpr Index kMaxBlocks = 4;
}  // namespace

BlockSpmv::BlockSpmv(const SparseMatrixCSC& A, int threads) : A_(A), threads_(threads) {
    const Index nnz = A.nonZeros(), nc = A.cols();
    const Index nb = std::clamp<Index>(nnz / kBlockNonzeros, 1, kMaxBlocks);
    const int* p = A.outerIndexPtr();
    bounds_.assign(1, 0);
    for (Index b = 1; b < nb; ++b) {  // the first column where the nonzeros reach b/nb of them
        const Index target = nnz * b / nb;
        bounds_.push_back(std::max(bounds_.back(), static_cast<Index>(std::lower_bound(p, p + nc + 1, target) - p)));
    }
    bounds_.push_back(nc);
    parts_.resize(static_cast<std::size_t>(nb - 1));
}

void BlockSpmv::apply(const VectorXd& x, VectorXd& y) {
    const Index n = A_.rows();
    const int nb = blocks();
    y.setZero(n);
    for (auto& v : parts_) v.setZero(n);
    const int* p = A_.outerIndexPtr();
    const int* ri = A_.innerIndexPtr();
    const double* val = A_.valuePtr();
    const auto block = [&](int b) {
        double* out = b == 0 ? y.data() : parts_[static_cast<std::size_t>(b - 1)].data();
        for (Index j = bounds_[static_cast<std::size_t>(b)]; j < bounds_[static_cast<std::size_t>(b) + 1]; ++j) {
            const double xj = x[j];
            for (int k = p[j]; k < p[j + 1]; ++k) out[ri[k]] += val[k] * xj;
        }
    };
    if (nb == 1) {
        block(0);
        return;
    }
    const int team = std::min(resolve_threads(threads_), nb);
#pragma omp parallel num_threads(team)
    {
#pragma omp for schedule(static)
        for (int b = 0; b < nb; ++b) block(b);
#pragma omp for schedule(static)
        for (Index i = 0; i < n; ++i) {
            double s = y[i];
            for (const auto& v : parts_) s += v[i];
            y[i] = s;
        }
    }
}

GmresResult gmres_right(const SparseMatrixCSC& A, const PreconditionFn& precond, const VectorXd& b, VectorXd& x,
                        double tol, Index restart, Index max_iterations, int threads) {
    GmresResult res;
    const Index n = b.size();
    x = VectorXd::Zero(n);
    const double bnorm = b.norm();
    if (bnorm == 0.0) {
        res.converged = true;
        return res;
    }
    BlockSpmv Av(A, threads);
    const Index m = std::max<Index>(1, std::min(restart, n));
    MatrixXd V(n, m + 1);
    MatrixXd H = MatrixXd::Zero(m + 1, m);
    VectorXd cs(m), sn(m), g(m + 1);
    VectorXd r = b, z, w, vj(n);
    while (true) {
        double beta = r.norm();
        res.residual = beta / bnorm;
        if (res.residual <= tol) {
            res.converged = true;
            return res;
        }
        if (res.iterations >= max_iterations) return res;
        V.col(0) = r / beta;
        g.setZero();
        g[0] = beta;
        H.setZero();
        Index j = 0;
        for (; j < m && res.iterations < max_iterations; ++j) {
            check_interrupt("GMRES iteration");
            vj = V.col(j);
            precond(vj, z);
            Av.apply(z, w);
            ++res.iterations;
            for (Index i = 0; i <= j; ++i) {  // modified Gram-Schmidt
                H(i, j) = w.dot(V.col(i));
                w -= H(i, j) * V.col(i);
            }
            H(j + 1, j) = w.norm();
            if (!std::isfinite(H(j + 1, j)))
                throw SolverError("GMRES: the Krylov vector became non-finite (singular preconditioner?)");
            if (H(j + 1, j) > 0.0) V.col(j + 1) = w / H(j + 1, j);
            for (Index i = 0; i < j; ++i) {  // earlier rotations
                const double t = cs[i] * H(i, j) + sn[i] * H(i + 1, j);
                H(i + 1, j) = -sn[i] * H(i, j) + cs[i] * H(i + 1, j);
                H(i, j) = t;
            }
            const double h = std::hypot(H(j, j), H(j + 1, j));
            cs[j] = h > 0.0 ? H(j, j) / h : 1.0;
            sn[j] = h > 0.0 ? H(j + 1, j) / h : 0.0;
            H(j, j) = h;
            H(j + 1, j) = 0.0;
            g[j + 1] = -sn[j] * g[j];
            g[j] = cs[j] * g[j];
            res.residual = std::fabs(g[j + 1]) / bnorm;
            if (res.residual <= tol || H(j, j) == 0.0) {
                ++j;
                break;
            }
        }
        // y = H^-1 g (upper triangular j x j), x += M^-1 V y
        VectorXd y = H.topLeftCorner(j, j).triangularView<Eigen::Upper>().solve(g.head(j));
        vj.noalias() = V.leftCols(j) * y;
        precond(vj, z);
        x += z;
        Av.apply(x, w);
        r = b - w;
        if (!r.allFinite()) throw SolverError("GMRES: the residual became non-finite (singular preconditioner?)");
    }
}

GmresResult gmres_right(const SparseMatrixCSC& A, const std::function<VectorXd(const VectorXd&)>& precond,
                        const VectorXd& b, VectorXd& x, double tol, Index restart, Index max_iterations) {
    return gmres_right(
        A, [&](const VectorXd& v, VectorXd& out) { out = precond(v); }, b, x, tol, restart, max_iterations, 1);
}

ProjectedFactor::ProjectedFactor(const LinearSolverOptions& options) {
    LinearSolverOptions lo = options;
    lo.symmetry = "symmetric";  // K+ is symmetric by construction (both triangles assembled)
    solver = make_linear_solver("cholmod", lo);
}

void ProjectedFactor::refactor(const SparseMatrixCSC& K_spd) {
    valid = false;
    solver->factorize(K_spd);
    factorize_seconds += solver->info().factorize_seconds;
    ++refactorizations;
    valid = true;
    stale = false;
    direct = false;
    fresh_rate = 0.0;
    excess_iterations = 0.0;
    const LinearSolverInfo& i = solver->info();
    const double bytes = 16.0 * i.factor_nnz + 12.0 * static_cast<double>(K_spd.nonZeros());  // per GMRES iteration
    const double nnz = static_cast<double>(K_spd.nonZeros());
    cost_iterations = (i.factor_flops > 0.0 && bytes > 0.0)
                          ? (kFlopsPerByte * i.factor_flops + kAssemblyBytes * nnz) / bytes : 0.0;
}

bool ProjectedFactor::count_excess(Index iterations, double residual, double limit) {
    if (!(limit > 0.0) || iterations < 1 || !(residual > 0.0) || !std::isfinite(residual)) return false;
    const double decades = -std::log10(residual), its = static_cast<double>(iterations);
    if (!(decades > 0.0)) return false;
    if (fresh_rate == 0.0) {  // the first solve on this factor sets the rate a fresh factor reaches
        fresh_rate = decades / its;
        return false;
    }
    excess_iterations += std::max(0.0, its - decades / fresh_rate);
    return excess_iterations >= limit;
}

}  // namespace myoscale::mechanics
