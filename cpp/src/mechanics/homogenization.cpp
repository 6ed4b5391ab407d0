// RVE homogenisation (SPEC.md §10); see homogenization.hpp.
#include "myoscale/mechanics/homogenization.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::mechanics {

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void check_finite(const double* v, std::size_t n, const char* what) {
    for (std::size_t k = 0; k < n; ++k)
        if (!std::isfinite(v[k]))
            throw NumericalError(std::string("homogenisation: ") + what + " entry " + std::to_string(k) + " is " +
                                 format_number(v[k]) + " (overflow in the RVE state)");
}
}  // namespace

void cell_responses(const MechanicsProblem& problem, const VectorXd& u, const LoadPoint& at, bool tangent,
                    std::vector<double>& P, std::vector<double>* A, int threads) {
    const ScniModel& m = problem.model();
    const Index n = m.n_cells();
    if (u.size() != 3 * problem.n_nodes())
        throw InputError("u must have 3 n_nodes = " + std::to_string(3 * problem.n_nodes()) + " entries");
    const std::vector<double> F = smoothed_deformation_gradients(m.gradients, u);
    check_finite(F.data(), F.size(), "F~");
    std::vector<double> alpha;
    if (at.activation && !at.activation->empty()) {
        if (static_cast<Index>(at.activation->size()) != n)
            throw InputError("activation must have one entry per cell");
        alpha.resize(n);
        for (Index L = 0; L < n; ++L) alpha[L] = std::min(1.0, std::max(0.0, (*at.activation)[L]));
    }
    P.assign(9 * n, 0.0);
    if (tangent && A) A->assign(81 * n, 0.0);
    std::vector<double> W(n);
    PointArrays in;
    in.F = F.data();
    in.N = m.fibres.empty() ? nullptr : m.fibres.data();
    in.alpha = alpha.empty() ? nullptr : alpha.data();
    in.n = n;
    ResponseArrays out;
    out.P = P.data();
    out.W = W.data();
    out.A = (tangent && A) ? A->data() : nullptr;
    problem.materials().evaluate(m.labels.data(), in, out, threads);
}

MatrixXd tangent_loads(const ScniModel& m, const std::vector<double>& A) {
    const Index n = m.n_cells();
    if (static_cast<Index>(A.size()) != 81 * n) throw InputError("tangent_loads: A must have 81 entries per cell");
    const auto& g = m.gradients;
    MatrixXd G = MatrixXd::Zero(3 * m.n_nodes(), 9);
    for (Index L = 0; L < n; ++L) {
        if (L % 4096 == 0) check_interrupt("homogenised tangent: right-hand sides");
        const double V = m.volumes[L];
        const double* a = &A[81 * L];
        for (auto p = g.indptr[L]; p < g.indptr[L + 1]; ++p) {
            const Index I = g.indices[p];
            const double* b = &g.values[3 * p];
            for (int i = 0; i < 3; ++i) {
                const double* r0 = a + 9 * (3 * i);  // rows iJ, J = 0..2
                for (int kl = 0; kl < 9; ++kl)
                    G(3 * I + i, kl) += V * (r0[kl] * b[0] + r0[9 + kl] * b[1] + r0[18 + kl] * b[2]);
            }
        }
    }
    return G;
}

HomogenizedResponse homogenize(const MechanicsProblem& problem, const VectorXd& u, const LoadPoint& at,
                               const HomogenizationOptions& options) {
    const ScniModel& m = problem.model();
    const Index n = m.n_cells();
    const Index ndof = 3 * problem.n_nodes();
    HomogenizedResponse r;
    auto t0 = std::chrono::steady_clock::now();
    std::vector<double> P, A;
    cell_responses(problem, u, at, options.tangent, P, options.tangent ? &A : nullptr, options.threads);
    const std::vector<double> F = smoothed_deformation_gradients(m.gradients, u);
    double V = 0.0;
    std::array<double, 81> Abar{};
    for (Index L = 0; L < n; ++L) {  // fixed cell order: results independent of the thread count
        const double w = m.volumes[L];
        V += w;
        for (int q = 0; q < 9; ++q) {
            r.P[q] += w * P[9 * L + q];
            r.F[q] += w * F[9 * L + q];
        }
        if (options.tangent)
            for (int q = 0; q < 81; ++q) Abar[q] += w * A[81 * L + q];
    }
    r.volume = V;
    for (int q = 0; q < 9; ++q) {
        r.P[q] /= V;
        r.F[q] /= V;
    }
    check_finite(r.P.data(), 9, "P̄");
    r.stress_seconds = seconds_since(t0);
    if (!options.tangent) return r;
    check_interrupt("homogenised tangent");

    t0 = std::chrono::steady_clock::now();
    require_memory("the homogenised tangent's 9 right-hand sides and solutions", 2.0 * 9.0 * 8.0 * ndof);
    SystemState s;
    problem.assemble(u, at, true, s, options.threads);
    const MatrixXd G = tangent_loads(m, A);
    r.assembly_seconds = seconds_since(t0);
    check_interrupt("homogenised tangent");

    t0 = std::chrono::steady_clock::now();
    auto solver = make_linear_solver(options.linear_solver);
    solver->factorize(s.K);  // once: the nine chi problems share it
    r.factorize_seconds = seconds_since(t0);
    r.linear_backend = solver->info().backend;
    check_interrupt("homogenised tangent");

    t0 = std::chrono::steady_clock::now();
    const MatrixXd chi = solver->solve_many(-G);
    const MatrixXd corr = G.transpose() * chi;  // (iJ, kl) = G^(iJ) . chi^(kl)
    r.A.resize(81);
    for (int a = 0; a < 9; ++a)
        for (int b = 0; b < 9; ++b) r.A[9 * a + b] = (Abar[9 * a + b] + corr(a, b)) / V;
    check_finite(r.A.data(), 81, "A^h");
    r.solve_seconds = seconds_since(t0);
    return r;
}

std::array<double, 9> boundary_average_gradient(const meshfree::CsrRows& psi, const std::vector<double>& weights,
                                                const std::vector<double>& normals, double volume,
                                                const VectorXd& u) {
    const Index Q = psi.n_rows;
    if (static_cast<Index>(weights.size()) != Q || static_cast<Index>(normals.size()) != 3 * Q)
        throw InputError("boundary_average_gradient: weights (Q) and normals (Q x 3) must match psi's " +
                         std::to_string(Q) + " points");
    if (u.size() != 3 * psi.n_cols) throw InputError("boundary_average_gradient: u must have 3 n_nodes entries");
    if (!(volume > 0.0) || !std::isfinite(volume)) throw InputError("volume must be finite and > 0");
    std::array<double, 9> out{};
    for (Index q = 0; q < Q; ++q) {
        double uh[3] = {0.0, 0.0, 0.0};
        for (auto p = psi.indptr[q]; p < psi.indptr[q + 1]; ++p)
            for (int i = 0; i < 3; ++i) uh[i] += psi.values[p] * u[3 * psi.indices[p] + i];
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) out[3 * i + J] += weights[q] * uh[i] * normals[3 * q + J];
    }
    for (int q = 0; q < 9; ++q) out[q] = out[q] / volume + ((q % 4 == 0) ? 1.0 : 0.0);
    return out;
}

}  // namespace myoscale::mechanics
