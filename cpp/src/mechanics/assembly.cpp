// Total-Lagrangian SCNI assembly (SPEC.md §8); see assembly.hpp.
#include "myoscale/mechanics/assembly.hpp"

#include "myoscale/core/parallel.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/validate.hpp"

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
    }
    // labels, fibres and activation: the materials' one check (material.hpp)
    materials.check_points(m.labels.data(), n, m.fibres.empty() ? nullptr : m.fibres.data(),
                           m.activation.empty() ? nullptr : m.activation.data());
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
    if (p < 0)
        throw PatternError("tangent entry (node " + std::to_string(I) + ", node " + std::to_string(K) +
                           ") outside the assembled sparsity pattern");
    const Index deg = adj_ptr_[K + 1] - adj_ptr_[K];
    return 9 * adj_ptr_[K] + 3 * k * deg + 3 * p + i;
}

namespace {
struct Evaluated {
    std::vector<double> P, A, W, sigma;
};

/// A finite state whose F~ overflows (|u| ~ 1e200: F or det F not finite) is a numerical
/// overflow, not an inversion: NumericalError naming the cell, before the material sees a
/// NaN det F and reports "det F = nan <= 0".
void check_no_overflow(const std::vector<double>& F, Index n) {
    for (Index L = 0; L < n; ++L) {
        const double* f = &F[9 * L];
        const double det = f[0] * (f[4] * f[8] - f[5] * f[7]) - f[1] * (f[3] * f[8] - f[5] * f[6]) +
                           f[2] * (f[3] * f[7] - f[4] * f[6]);
        if (!std::isfinite(det))
            throw NumericalError("the deformation gradient of cell " + std::to_string(L) +
                                 " overflows (det F~ = " + format_number(det) +
                                 "): the displacements are too large for double precision");
    }
}

Evaluated evaluate_cells(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         const std::vector<double>* given, bool tangent, bool cauchy, int threads) {
    const Index n = m.n_cells();
    const std::vector<double> F = smoothed_deformation_gradients(m.gradients, u);
    check_no_overflow(F, n);
    std::vector<double> alpha;
    if (given && !given->empty()) {
        if (static_cast<Index>(given->size()) != n) throw InputError("activation must have one entry per cell");
        alpha.resize(n);
        for (Index L = 0; L < n; ++L) alpha[L] = std::min(1.0, std::max(0.0, (*given)[L]));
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

/// K_(a i)(c k) += sum_L b_J^a A_iJkL b_L^c V_L for every cell L and every pair (a, c) of
/// its gradient row. Column-node major: for each column node K, the cells whose row holds K
/// add into K's three columns (3 x deg x 3 doubles, cache resident) one after the other;
/// scattering cell by cell instead wanders over the whole tangent (10^4 nodes: 340 MB) and
/// is bound by cache misses. Only the lower block triangle is computed (K is symmetric) and
/// then mirrored, which halves the work. Parallel over blocks of column nodes: no two threads write
/// the same entry, and every entry gets its cell contributions in cell order whatever the
/// thread count (bit-identical results).
/// mask (optional): only cells with mask[L] != 0 contribute.
void scatter_tangent(const ScniModel& m, const std::vector<double>& Aall, const TangentPattern& pattern,
                     double* val, int threads, const std::vector<char>* mask = nullptr) {
    const auto& g = m.gradients;
    const Index n = m.n_cells();
    const Index n_nodes = m.n_nodes();
    // node K -> the (cell L, entry p of L's row) pairs that hold K, in cell order
    std::vector<std::int64_t> tptr(n_nodes + 1, 0), tentry(g.indptr[n]), tcell(g.indptr[n]);
    for (Index L = 0; L < n; ++L)
        for (auto p = g.indptr[L]; p < g.indptr[L + 1]; ++p) ++tptr[g.indices[p] + 1];
    for (Index K = 0; K < n_nodes; ++K) tptr[K + 1] += tptr[K];
    {
        std::vector<std::int64_t> fill(tptr.begin(), tptr.end() - 1);
        for (Index L = 0; L < n; ++L)
            for (auto p = g.indptr[L]; p < g.indptr[L + 1]; ++p) {
                const auto e = fill[g.indices[p]]++;
                tentry[e] = p;
                tcell[e] = L;
            }
    }
    const int blocks = block_count(n_nodes, threads, 256);
    parallel_blocks(n_nodes, blocks, [&](int, Index lo, Index hi) {
        std::vector<Index> pos;
        double C[27];  // C_{iJ,k} = A_iJkL b_L^K V for the current (cell, column node K)
        for (Index Kn = lo; Kn < hi; ++Kn) {
            if ((Kn - lo) % 64 == 0 && interrupt_requested()) return;
            const Index self = pattern.neighbour_position(Kn, Kn);
            Index base[3];
            for (int k = 0; k < 3; ++k) base[k] = pattern.offset(Kn, 0, Kn, k) - 3 * self;
            for (auto e = tptr[Kn]; e < tptr[Kn + 1]; ++e) {
                const auto pc = tentry[e];
                const Index L = tcell[e];
                if (mask && !(*mask)[L]) continue;
                const auto p0 = g.indptr[L], p1 = g.indptr[L + 1];
                const Index nl = p1 - p0;
                const double V = m.volumes[L];
                const double* A = &Aall[81 * L];
                const double* bc = &g.values[3 * pc];
                for (int r = 0; r < 9; ++r)
                    for (int k = 0; k < 3; ++k)
                        C[3 * r + k] = V * (A[9 * r + 3 * k] * bc[0] + A[9 * r + 3 * k + 1] * bc[1] +
                                            A[9 * r + 3 * k + 2] * bc[2]);
                pos.resize(nl);
                for (Index a = 0; a < nl; ++a) {
                    // lower block triangle only (row node >= column node); mirrored below
                    if (g.indices[p0 + a] < Kn) {
                        pos[a] = -1;
                        continue;
                    }
                    pos[a] = pattern.neighbour_position(Kn, g.indices[p0 + a]);
                    if (pos[a] < 0) throw PatternError("tangent entry outside the assembled sparsity pattern");
                }
                for (int k = 0; k < 3; ++k) {
                    double* col = val + base[k];
                    for (Index a = 0; a < nl; ++a) {
                        if (pos[a] < 0) continue;
                        const double* b = &g.values[3 * (p0 + a)];
                        double* out = col + 3 * pos[a];
                        for (int i = 0; i < 3; ++i)  // K_(a i)(c k) += b_J^a C_{iJ,k}
                            out[i] += b[0] * C[3 * (3 * i) + k] + b[1] * C[3 * (3 * i + 1) + k] +
                                      b[2] * C[3 * (3 * i + 2) + k];
                    }
                }
            }
        }
    });
    check_interrupt("tangent assembly");
    // K is symmetric (A_iJkL = A_kLiJ): the upper block triangle is the transpose of the lower.
    parallel_blocks(n_nodes, blocks, [&](int, Index lo, Index hi) {
        for (Index Kn = lo; Kn < hi; ++Kn) {
            const Index below = pattern.neighbour_position(Kn, Kn);  // neighbours I < Kn come first
            const Index dK = pattern.degree(Kn), cK = pattern.column_start(Kn);
            for (Index p = 0; p < below; ++p) {
                const Index I = pattern.neighbour(Kn, p);
                const Index q = pattern.neighbour_position(I, Kn);
                const Index dI = pattern.degree(I), cI = pattern.column_start(I);
                for (int k = 0; k < 3; ++k)
                    for (int i = 0; i < 3; ++i)  // K_(I i)(Kn k) = K_(Kn k)(I i)
                        val[cK + 3 * k * dK + 3 * p + i] = val[cI + 3 * i * dI + 3 * q + k];
            }
        }
    });
}

}  // namespace

std::vector<double> scaled_activation(const ScniModel& m, double alpha_scale) {
    std::vector<double> a(m.activation.size());
    for (std::size_t L = 0; L < a.size(); ++L) a[L] = alpha_scale * m.activation[L];
    return a;
}

double assemble_internal(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         double alpha_scale, const TangentPattern& pattern, VectorXd& R, SparseMatrixCSC* K,
                         int threads) {
    const std::vector<double> alpha = scaled_activation(m, alpha_scale);
    return assemble_internal(m, materials, u, &alpha, pattern, R, K, threads);
}

bool psd_correction(const double* A, double* D) {
    using M9 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;
    const Eigen::Map<const M9> a(A);
    const M9 sym = 0.5 * (a + a.transpose());
    Eigen::SelfAdjointEigenSolver<M9> es(sym);
    if (es.info() != Eigen::Success) return false;
    const auto& lam = es.eigenvalues();  // ascending
    const double cut = -1e-12 * std::max(std::fabs(lam[0]), std::fabs(lam[8]));
    if (!(lam[0] < cut)) return false;
    M9 d = M9::Zero();
    for (int q = 0; q < 9 && lam[q] < cut; ++q) d -= lam[q] * es.eigenvectors().col(q) * es.eigenvectors().col(q).transpose();
    Eigen::Map<M9> out(D);
    out = d;
    return true;
}

double assemble_internal(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         const std::vector<double>* alpha, const TangentPattern& pattern, VectorXd& R,
                         SparseMatrixCSC* K, int threads) {
    return assemble_internal(m, materials, u, alpha, pattern, R, K, nullptr, nullptr, threads);
}

double assemble_internal(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                         const std::vector<double>* alpha, const TangentPattern& pattern, VectorXd& R,
                         SparseMatrixCSC* K, SparseMatrixCSC* K_delta, Index* projected_cells, int threads) {
    const Index n = m.n_cells();
    const Evaluated e = evaluate_cells(m, materials, u, alpha, K != nullptr || K_delta != nullptr, false, threads);
    const auto& g = m.gradients;
    if (R.size() != 3 * m.n_nodes()) R = VectorXd::Zero(3 * m.n_nodes());
    double energy = 0.0;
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
    }
    if (K) scatter_tangent(m, e.A, pattern, K->valuePtr(), threads);
    if (K_delta) {
        std::vector<double> D(e.A.size(), 0.0);
        std::vector<char> changed(n, 0);
        parallel_blocks(n, block_count(n, threads, 512), [&](int, Index lo, Index hi) {
            for (Index L = lo; L < hi; ++L) changed[L] = psd_correction(&e.A[81 * L], &D[81 * L]) ? 1 : 0;
        });
        Index count = 0;
        for (char c : changed) count += c;
        if (projected_cells) *projected_cells = count;
        if (count > 0) scatter_tangent(m, D, pattern, K_delta->valuePtr(), threads, &changed);
    }
    return energy;
}

std::vector<double> cell_cauchy_stress(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                                       double alpha_scale, int threads) {
    const std::vector<double> alpha = scaled_activation(m, alpha_scale);
    return cell_cauchy_stress(m, materials, u, &alpha, threads);
}

std::vector<double> cell_cauchy_stress(const ScniModel& m, const MaterialAssignment& materials, const VectorXd& u,
                                       const std::vector<double>* alpha, int threads) {
    return evaluate_cells(m, materials, u, alpha, false, true, threads).sigma;
}

}  // namespace myoscale::mechanics
