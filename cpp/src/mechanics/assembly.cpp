// Total-Lagrangian SCNI assembly (SPEC.md §8); see assembly.hpp.
#include "myoscale/mechanics/assembly.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"

namespace myoscale::mechanics {

void validate(const ScniModel& m, const MaterialAssignment& materials) {
    const Index n = m.n_cells();
    if (m.gradients.width != 3) throw InputError("smoothed gradients must carry 3 components per entry (3D)");
    if (static_cast<Index>(m.gradients.indptr.size()) != n + 1)
        throw InputError("smoothed gradients: indptr must have n_cells + 1 entries");
    if (static_cast<Index>(m.volumes.size()) != n)
        throw InputError("volumes must have one entry per cell (" + std::to_string(n) + ")");
    if (static_cast<Index>(m.labels.size()) != n)
        throw InputError("labels must have one entry per cell (" + std::to_string(n) + ")");
    if (!m.fibres.empty() && static_cast<Index>(m.fibres.size()) != 3 * n)
        throw InputError("fibres must have shape (n_cells, 3)");
    if (!m.activation.empty() && static_cast<Index>(m.activation.size()) != n)
        throw InputError("activation must have one entry per cell");
    for (Index L = 0; L < n; ++L) {
        if (!(m.volumes[L] > 0.0) || !std::isfinite(m.volumes[L]))
            throw InputError("cell " + std::to_string(L) + " has volume " + std::to_string(m.volumes[L]) +
                             " (must be finite and > 0)");
        if (!materials.has(m.labels[L]))
            throw InputError("node " + std::to_string(L) + " has label " + std::to_string(m.labels[L]) +
                             ", which has no material assigned");
        if (m.fibres.empty() && materials.material(m.labels[L]).uses_fibre())
            throw InputError("label " + std::to_string(m.labels[L]) + " uses law '" +
                             materials.material(m.labels[L]).law() + "', which needs fibre directions");
    }
    for (double v : m.gradients.values)
        if (!std::isfinite(v)) throw InputError("smoothed gradients contain non-finite values");
    for (auto c : m.gradients.indices)
        if (c < 0 || c >= m.n_nodes()) throw InputError("smoothed gradients: column index out of range");
}

std::vector<double> smoothed_deformation_gradients(const meshfree::CsrRows& g, const VectorXd& u) {
    const Index n = g.n_rows;
    std::vector<double> F(9 * n, 0.0);
    for (Index L = 0; L < n; ++L) {
        double* f = &F[9 * L];
        f[0] = f[4] = f[8] = 1.0;
        for (auto p = g.indptr[L]; p < g.indptr[L + 1]; ++p) {
            const Index I = g.indices[p];
            const double* b = &g.values[3 * p];
            for (int i = 0; i < 3; ++i) {
                const double ui = u[3 * I + i];
                for (int J = 0; J < 3; ++J) f[3 * i + J] += ui * b[J];
            }
        }
    }
    return F;
}

TangentPattern::TangentPattern(Index n_nodes, const std::vector<const meshfree::CsrRows*>& rows) : n_nodes_(n_nodes) {
    // node -> (matrix, row) incidence, then the union of the rows of each node
    std::vector<std::int64_t> count(n_nodes + 1, 0);
    for (const auto* M : rows)
        for (auto c : M->indices) ++count[c + 1];
    for (Index i = 0; i < n_nodes; ++i) count[i + 1] += count[i];
    std::vector<std::int64_t> fill(count.begin(), count.end() - 1);
    std::vector<std::pair<const meshfree::CsrRows*, std::int64_t>> inc(count[n_nodes]);
    for (const auto* M : rows)
        for (Index r = 0; r < M->n_rows; ++r)
            for (auto p = M->indptr[r]; p < M->indptr[r + 1]; ++p) inc[fill[M->indices[p]]++] = {M, r};
    std::vector<std::int64_t> mark(n_nodes, -1), list;
    adj_ptr_.assign(n_nodes + 1, 0);
    for (Index K = 0; K < n_nodes; ++K) {
        list.clear();
        for (auto q = count[K]; q < count[K + 1]; ++q) {
            const auto* M = inc[q].first;
            const auto r = inc[q].second;
            for (auto p = M->indptr[r]; p < M->indptr[r + 1]; ++p) {
                const auto I = M->indices[p];
                if (mark[I] != K) { mark[I] = K; list.push_back(I); }
            }
        }
        if (list.empty()) list.push_back(K);  // a node outside every row keeps its diagonal block
        std::sort(list.begin(), list.end());
        adj_idx_.insert(adj_idx_.end(), list.begin(), list.end());
        adj_ptr_[K + 1] = static_cast<std::int64_t>(adj_idx_.size());
    }
    if (9.0 * static_cast<double>(adj_idx_.size()) > 2.0e9)
        throw InputError("tangent has too many nonzeros for 32-bit sparse indices");
}

SparseMatrixCSC TangentPattern::zero_matrix() const {
    const Index n = 3 * n_nodes_;
    SparseMatrixCSC K(n, n);
    K.resizeNonZeros(nnz());
    int* outer = K.outerIndexPtr();
    int* inner = K.innerIndexPtr();
    double* val = K.valuePtr();
    outer[0] = 0;
    for (Index Kn = 0; Kn < n_nodes_; ++Kn) {
        const Index deg = adj_ptr_[Kn + 1] - adj_ptr_[Kn];
        for (int k = 0; k < 3; ++k) {
            const Index c = 3 * Kn + k;
            const Index start = 9 * adj_ptr_[Kn] + 3 * k * deg;
            for (Index p = 0; p < deg; ++p)
                for (int i = 0; i < 3; ++i) {
                    inner[start + 3 * p + i] = static_cast<int>(3 * adj_idx_[adj_ptr_[Kn] + p] + i);
                    val[start + 3 * p + i] = 0.0;
                }
            outer[c + 1] = static_cast<int>(start + 3 * deg);
        }
    }
    return K;
}

Index TangentPattern::neighbour_position(Index K, Index I) const {
    const auto* b = adj_idx_.data() + adj_ptr_[K];
    const auto* e = adj_idx_.data() + adj_ptr_[K + 1];
    const auto* it = std::lower_bound(b, e, static_cast<std::int64_t>(I));
    return (it != e && *it == I) ? static_cast<Index>(it - b) : -1;
}

Index TangentPattern::offset(Index I, int i, Index K, int k) const {
    const Index p = neighbour_position(K, I);
    if (p < 0) throw NumericalError("tangent entry outside the assembled sparsity pattern");
    const Index deg = adj_ptr_[K + 1] - adj_ptr_[K];
    return 9 * adj_ptr_[K] + 3 * k * deg + 3 * p + i;
}

namespace {
struct Evaluated {
    std::vector<double> P, A, W, sigma;
};

Evaluated evaluate_cells(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         double alpha_scale, bool tangent, bool cauchy, int threads) {
    const Index n = m.n_cells();
    const std::vector<double> F = smoothed_deformation_gradients(m.gradients, u);
    std::vector<double> alpha;
    if (!m.activation.empty()) {
        alpha.resize(n);
        for (Index L = 0; L < n; ++L) alpha[L] = std::min(1.0, std::max(0.0, alpha_scale * m.activation[L]));
    }
    Evaluated e;
    e.P.resize(9 * n);
    e.W.resize(n);
    if (tangent) e.A.resize(81 * n);
    if (cauchy) e.sigma.resize(9 * n);
    PointArrays in;
    in.F = F.data();
    in.N = m.fibres.empty() ? nullptr : m.fibres.data();
    in.alpha = alpha.empty() ? nullptr : alpha.data();
    in.n = n;
    ResponseArrays out;
    out.P = e.P.data();
    out.W = e.W.data();
    out.A = tangent ? e.A.data() : nullptr;
    out.sigma = cauchy ? e.sigma.data() : nullptr;
    materials.evaluate(m.labels.data(), in, out, threads);
    return e;
}
}  // namespace

double assemble_internal(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         double alpha_scale, const TangentPattern& pattern, VectorXd& R, SparseMatrixCSC* K,
                         int threads) {
    const Index n = m.n_cells();
    const Evaluated e = evaluate_cells(m, materials, u, alpha_scale, K != nullptr, false, threads);
    const auto& g = m.gradients;
    if (R.size() != 3 * m.n_nodes()) R = VectorXd::Zero(3 * m.n_nodes());
    double energy = 0.0;
    double* val = K ? K->valuePtr() : nullptr;
    std::vector<double> C;        // (A b_c)_{iJ, k} per local node c: 9 x 3 each
    std::vector<Index> pos;       // neighbour positions of local nodes
    for (Index L = 0; L < n; ++L) {
        const double V = m.volumes[L];
        energy += e.W[L] * V;
        const double* P = &e.P[9 * L];
        const auto p0 = g.indptr[L], p1 = g.indptr[L + 1];
        for (auto p = p0; p < p1; ++p) {  // R_iI += P_iJ b_JI V
            const Index I = g.indices[p];
            const double* b = &g.values[3 * p];
            for (int i = 0; i < 3; ++i)
                R[3 * I + i] += V * (P[3 * i] * b[0] + P[3 * i + 1] * b[1] + P[3 * i + 2] * b[2]);
        }
        if (!K) continue;
        const double* A = &e.A[81 * L];
        const Index nl = p1 - p0;
        C.assign(27 * nl, 0.0);
        for (Index c = 0; c < nl; ++c) {  // C_{iJ,k}(c) = A_iJkL b_L^c V
            const double* b = &g.values[3 * (p0 + c)];
            for (int r = 0; r < 9; ++r)
                for (int k = 0; k < 3; ++k)
                    C[27 * c + 3 * r + k] =
                        V * (A[9 * r + 3 * k] * b[0] + A[9 * r + 3 * k + 1] * b[1] + A[9 * r + 3 * k + 2] * b[2]);
        }
        for (Index c = 0; c < nl; ++c) {  // column node Kn = node of c
            const Index Kn = g.indices[p0 + c];
            pos.resize(nl);
            for (Index a = 0; a < nl; ++a) pos[a] = pattern.neighbour_position(Kn, g.indices[p0 + a]);
            for (int k = 0; k < 3; ++k) {
                const Index base = pattern.offset(Kn, 0, Kn, k) - 3 * pattern.neighbour_position(Kn, Kn);
                for (Index a = 0; a < nl; ++a) {
                    if (pos[a] < 0) throw NumericalError("tangent entry outside the assembled sparsity pattern");
                    const double* b = &g.values[3 * (p0 + a)];
                    double* out = val + base + 3 * pos[a];
                    for (int i = 0; i < 3; ++i)  // K_(a i)(c k) += b_J^a C_{iJ,k}(c)
                        out[i] += b[0] * C[27 * c + 3 * (3 * i) + k] + b[1] * C[27 * c + 3 * (3 * i + 1) + k] +
                                  b[2] * C[27 * c + 3 * (3 * i + 2) + k];
                }
            }
        }
    }
    return energy;
}

std::vector<double> cell_cauchy_stress(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                                       double alpha_scale, int threads) {
    return evaluate_cells(m, materials, u, alpha_scale, false, true, threads).sigma;
}

}  // namespace myoscale::mechanics
