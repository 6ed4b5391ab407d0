// Right-preconditioned GMRES and the projected factor; see newton_krylov.hpp.
#include "myoscale/mechanics/newton_krylov.hpp"

#include <cmath>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"

namespace myoscale::mechanics {

GmresResult gmres_right(const SparseMatrixCSC& A, const std::function<VectorXd(const VectorXd&)>& precond,
                        const VectorXd& b, VectorXd& x, double tol, Index restart, Index max_iterations) {
    GmresResult res;
    const Index n = b.size();
    x = VectorXd::Zero(n);
    const double bnorm = b.norm();
    if (bnorm == 0.0) {
        res.converged = true;
        return res;
    }
    const Index m = std::max<Index>(1, std::min(restart, n));
    MatrixXd V(n, m + 1);
    MatrixXd H = MatrixXd::Zero(m + 1, m);
    VectorXd cs(m), sn(m), g(m + 1);
    VectorXd r = b;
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
            VectorXd w = A * precond(V.col(j));
            ++res.iterations;
            for (Index i = 0; i <= j; ++i) {  // modified Gram-Schmidt
                H(i, j) = w.dot(V.col(i));
                w -= H(i, j) * V.col(i);
            }
            H(j + 1, j) = w.norm();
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
        x += precond(V.leftCols(j) * y);
        r = b - A * x;
        if (!r.allFinite()) throw SolverError("GMRES: the residual became non-finite (singular preconditioner?)");
    }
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
}

}  // namespace myoscale::mechanics
