// Coarse-cell dilatation for SCNI with sub-cells (issue 16); see volumetric.hpp.
#include "myoscale/mechanics/volumetric.hpp"

#include <algorithm>
#include <cmath>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/mechanics/materials/decoupled.hpp"
#include "myoscale/mechanics/materials/registry.hpp"

namespace myoscale::mechanics {

std::vector<std::string> volumetric_split_laws() {
    return {"mooney_rivlin", "reduced_polynomial", "blemker_muscle", "muscle_matrix", "asymmetric_ct"};
}

namespace {

std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
}

/// F of row r of g at u (row-major 3x3), its determinant and cofactor cof = J F^-T.
struct RowKinematics {
    double F[9], cof[9], J;
};

RowKinematics row_kinematics(const meshfree::CsrRows& g, Index r, const VectorXd& u) {
    RowKinematics k{};
    double* f = k.F;
    f[0] = f[4] = f[8] = 1.0;
    for (auto p = g.indptr[r]; p < g.indptr[r + 1]; ++p) {
        const Index I = g.indices[p];
        const double* b = &g.values[3 * p];
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) f[3 * i + J] += u[3 * I + i] * b[J];
    }
    double* c = k.cof;
    c[0] = f[4] * f[8] - f[5] * f[7];
    c[1] = f[5] * f[6] - f[3] * f[8];
    c[2] = f[3] * f[7] - f[4] * f[6];
    c[3] = f[2] * f[7] - f[1] * f[8];
    c[4] = f[0] * f[8] - f[2] * f[6];
    c[5] = f[1] * f[6] - f[0] * f[7];
    c[6] = f[1] * f[5] - f[2] * f[4];
    c[7] = f[2] * f[3] - f[0] * f[5];
    c[8] = f[0] * f[4] - f[1] * f[3];
    k.J = f[0] * c[0] + f[1] * c[1] + f[2] * c[2];
    return k;
}

/// One family of rows (coarse cells or sub-cells) with its per-row weight and bulk modulus.
struct RowSet {
    const meshfree::CsrRows* g;
    const std::vector<double>* weight;  ///< V_c or V_L
    const std::vector<double>* K;
    double sign;                        ///< +1 coarse, -1 sub-cells
};

/// Column-node incidence of a CSR (node -> entries p that hold it, with their row), built once.
VolumetricTerm::ColumnIncidence column_incidence(const meshfree::CsrRows& g, Index n_nodes) {
    VolumetricTerm::ColumnIncidence t;
    t.ptr.assign(n_nodes + 1, 0);
    t.entry.resize(g.indptr[g.n_rows]);
    t.row.resize(g.indptr[g.n_rows]);
    for (auto c : g.indices) ++t.ptr[c + 1];
    for (Index K = 0; K < n_nodes; ++K) t.ptr[K + 1] += t.ptr[K];
    std::vector<std::int64_t> fill(t.ptr.begin(), t.ptr.end() - 1);
    for (Index r = 0; r < g.n_rows; ++r)
        for (auto p = g.indptr[r]; p < g.indptr[r + 1]; ++p) {
            const auto e = fill[g.indices[p]]++;
            t.entry[e] = p;
            t.row[e] = r;
        }
    return t;
}

/// Positions of row r's nodes in node Kn's sorted neighbour list (both sorted: one merge walk).
void row_positions(const meshfree::CsrRows& g, Index r, const TangentPattern& pat, Index Kn, std::vector<Index>& pos) {
    const auto p0 = g.indptr[r], p1 = g.indptr[r + 1];
    pos.resize(p1 - p0);
    const Index deg = pat.degree(Kn);
    Index q = 0;
    for (auto p = p0; p < p1; ++p) {
        const Index I = g.indices[p];
        while (q < deg && pat.neighbour(Kn, q) < I) ++q;
        if (q == deg || pat.neighbour(Kn, q) != I)
            throw PatternError("tangent entry (node " + std::to_string(I) + ", node " + std::to_string(Kn) +
                               ") outside the assembled sparsity pattern");
        pos[p - p0] = q;
    }
}

}  // namespace

struct VolumetricScratch {
    // per row: coefficients of the rank-two blocks, per entry: c = cof b (3 doubles)
    std::vector<double> alpha, beta, c;
};

VolumetricTerm::VolumetricTerm(const ScniModel& model, const MaterialAssignment& materials,
                               std::vector<std::int64_t> cell_node)
    : model_(model), materials_(materials), cell_node_(std::move(cell_node)) {
    const Index n = model.n_cells(), n_nodes = model.n_nodes();
    if (static_cast<Index>(cell_node_.size()) != n)
        throw InputError("volumetric treatment: cell_node must have one entry per cell (" + std::to_string(n) + ")");
    for (auto c : cell_node_)
        if (c < 0 || c >= n_nodes) throw InputError("volumetric treatment: cell_node: node index out of range");
    for (auto label : materials.labels()) {
        const Material& law = materials.material(label);
        if (!dynamic_cast<const DecoupledMaterial*>(&law))
            throw InputError("volumetric treatment (volumetric=True): law '" + law.law() + "' of label " +
                             std::to_string(label) +
                             " has no volumetric split W = W̄(Ī1, Ī2, Ī4) + (K/2)(J − 1)²; the laws that "
                             "support it: " + join(volumetric_split_laws()));
    }
    cell_K_.resize(n);
    for (Index L = 0; L < n; ++L) cell_K_[L] = materials.material(model.labels[L]).bulk_modulus();
    // sub-cells of each node, in cell order
    std::vector<std::int64_t> cnt(n_nodes + 1, 0);
    for (auto c : cell_node_) ++cnt[c + 1];
    for (Index I = 0; I < n_nodes; ++I) cnt[I + 1] += cnt[I];
    std::vector<std::int64_t> fill(cnt.begin(), cnt.end() - 1), members(n);
    for (Index L = 0; L < n; ++L) members[fill[cell_node_[L]]++] = L;
    const auto& g = model.gradients;
    coarse_.n_cols = n_nodes;
    coarse_.width = 3;
    coarse_.indptr.push_back(0);
    cell_coarse_.assign(n, -1);
    std::vector<std::int64_t> mark(n_nodes, -1), list;
    std::vector<double> acc(3 * n_nodes, 0.0);
    for (Index I = 0; I < n_nodes; ++I) {
        if (cnt[I + 1] == cnt[I]) continue;
        const auto row = static_cast<std::int64_t>(coarse_node_.size());
        list.clear();
        double Vc = 0.0, KV = 0.0;
        for (auto m = cnt[I]; m < cnt[I + 1]; ++m) {
            const Index L = members[m];
            cell_coarse_[L] = row;
            const double V = model.volumes[L];
            Vc += V;
            KV += V * cell_K_[L];
            for (auto p = g.indptr[L]; p < g.indptr[L + 1]; ++p) {
                const auto c = g.indices[p];
                if (mark[c] != I) {
                    mark[c] = I;
                    list.push_back(c);
                    acc[3 * c] = acc[3 * c + 1] = acc[3 * c + 2] = 0.0;
                }
                for (int d = 0; d < 3; ++d) acc[3 * c + d] += V * g.values[3 * p + d];
            }
        }
        std::sort(list.begin(), list.end());
        for (auto c : list) {
            coarse_.indices.push_back(c);
            for (int d = 0; d < 3; ++d) coarse_.values.push_back(acc[3 * c + d] / Vc);
        }
        coarse_.indptr.push_back(static_cast<std::int64_t>(coarse_.indices.size()));
        coarse_node_.push_back(I);
        coarse_volume_.push_back(Vc);
        coarse_K_.push_back(KV / Vc);
    }
    coarse_.n_rows = static_cast<Index>(coarse_node_.size());
    inc_[0] = column_incidence(coarse_, n_nodes);
    inc_[1] = column_incidence(g, n_nodes);
}

void VolumetricTerm::validate(Index n_nodes) const {
    if (n_nodes != model_.n_nodes()) throw InputError("volumetric treatment: node count differs from the model's");
}

void VolumetricTerm::fingerprint(std::uint64_t& h) const {
    const char tag[] = "volumetric";
    hash_bytes(h, tag, sizeof tag);
    hash_vector(h, cell_node_);
    hash_vector(h, coarse_K_);
}

std::vector<double> VolumetricTerm::coarse_dilatation(const VectorXd& u) const {
    std::vector<double> J(coarse_.n_rows);
    for (Index r = 0; r < coarse_.n_rows; ++r) J[r] = row_kinematics(coarse_, r, u).J;
    return J;
}

std::vector<double> VolumetricTerm::pressure_shift(const VectorXd& u) const {
    if (u.size() != 3 * model_.n_nodes()) throw InputError("u must have 3 n_nodes entries");
    const std::vector<double> Jc = coarse_dilatation(u);
    std::vector<double> out(model_.n_cells());
    for (Index L = 0; L < model_.n_cells(); ++L) {
        const double JL = row_kinematics(model_.gradients, L, u).J;
        const auto c = cell_coarse_[L];
        out[L] = coarse_K_[c] * (Jc[c] - 1.0) - cell_K_[L] * (JL - 1.0);
    }
    return out;
}

void VolumetricTerm::add(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern, bool tangent,
                         SystemState& s, int threads) const {
    const Index n_nodes = model_.n_nodes();
    const RowSet sets[2] = {{&coarse_, &coarse_volume_, &coarse_K_, 1.0},
                            {&model_.gradients, &model_.volumes, &cell_K_, -1.0}};
    VolumetricScratch scratch[2];
    // residual and energy; per row the tangent's coefficients and c = cof b per entry
    for (int k = 0; k < 2; ++k) {
        const RowSet& rs = sets[k];
        const auto& g = *rs.g;
        auto& sc = scratch[k];
        sc.alpha.resize(g.n_rows);
        sc.beta.resize(g.n_rows);
        sc.c.resize(3 * g.indptr[g.n_rows]);
        for (Index r = 0; r < g.n_rows; ++r) {
            const RowKinematics kin = row_kinematics(g, r, u);
            const double J = kin.J;
            if (!std::isfinite(J))
                throw NumericalError("volumetric treatment: the dilatation of " +
                                     std::string(k == 0 ? "the cell of node " : "sub-cell ") +
                                     std::to_string(k == 0 ? coarse_node_[r] : r) + " overflows (J = " +
                                     format_number(J) + ")");
            if (!(J > 0.0))
                throw InvertedConfigurationError("volumetric treatment: the cell of node " +
                                                 std::to_string(k == 0 ? coarse_node_[r] : cell_node_[r]) +
                                                 " is inverted (det F = " + format_number(J) + " <= 0)");
            const double w = rs.sign * (*rs.weight)[r], K = (*rs.K)[r];
            s.energy += w * 0.5 * K * (J - 1.0) * (J - 1.0);
            const double pw = w * K * (J - 1.0);
            sc.alpha[r] = w * K * (2.0 - 1.0 / J);
            sc.beta[r] = -w * K * (J - 1.0) / J;
            for (auto p = g.indptr[r]; p < g.indptr[r + 1]; ++p) {
                const double* b = &g.values[3 * p];
                double* c = &sc.c[3 * p];
                for (int i = 0; i < 3; ++i) c[i] = kin.cof[3 * i] * b[0] + kin.cof[3 * i + 1] * b[1] + kin.cof[3 * i + 2] * b[2];
                const Index I = g.indices[p];
                for (int i = 0; i < 3; ++i) s.R[3 * I + i] += pw * c[i];
            }
        }
    }
    if (!tangent) return;
    // Column-node major (as the internal scatter): blocks of column nodes per thread, each entry
    // gets its row contributions in a fixed order whatever the thread count.
    // block (I, Kn)_ik += alpha c^I_i c^K_k + beta c^K_i c^I_k
    auto scatter_rank2 = [&](double* val, const double* alpha_override, const double* beta_override, int k_only) {
        const int blocks = block_count(n_nodes, threads, 256);
        parallel_blocks(n_nodes, blocks, [&](int, Index lo, Index hi) {
            std::vector<Index> pos;
            for (Index Kn = lo; Kn < hi; ++Kn) {
                if ((Kn - lo) % 64 == 0 && interrupt_requested()) return;
                const Index deg = pattern.degree(Kn), col0 = pattern.column_start(Kn);
                for (int k = 0; k < 2; ++k) {
                    if (k_only >= 0 && k != k_only) continue;
                    const auto& g = *sets[k].g;
                    const auto& sc = scratch[k];
                    const auto& t = inc_[k];
                    for (auto e = t.ptr[Kn]; e < t.ptr[Kn + 1]; ++e) {
                        const Index r = t.row[e];
                        const double al = alpha_override ? alpha_override[r] : sc.alpha[r];
                        const double be = beta_override ? beta_override[r] : sc.beta[r];
                        const double* cK = &sc.c[3 * t.entry[e]];
                        const double aK[3] = {al * cK[0], al * cK[1], al * cK[2]};
                        const double bK[3] = {be * cK[0], be * cK[1], be * cK[2]};
                        row_positions(g, r, pattern, Kn, pos);
                        const auto p0 = g.indptr[r];
                        const Index nl = static_cast<Index>(pos.size());
                        for (Index a = 0; a < nl; ++a) {
                            const double* cI = &sc.c[3 * (p0 + a)];
                            double* out = val + col0 + 3 * pos[a];
                            for (int kk = 0; kk < 3; ++kk) {
                                double* o = out + 3 * kk * deg;
                                o[0] += cI[0] * aK[kk] + bK[0] * cI[kk];
                                o[1] += cI[1] * aK[kk] + bK[1] * cI[kk];
                                o[2] += cI[2] * aK[kk] + bK[2] * cI[kk];
                            }
                        }
                    }
                }
            }
        });
        check_interrupt("volumetric tangent assembly");
    };
    scatter_rank2(s.K.valuePtr(), nullptr, nullptr, -1);
    if (!s.projected) return;
    // K+ (the correction part; K is added by the problem): the coarse term keeps U'' ∂J ⊗ ∂J only,
    // i.e. minus its U' ∂²J part: alpha' = -w K (J-1)/J = beta, beta' = -beta.
    {
        const auto& sc = scratch[0];
        std::vector<double> a2(sc.beta), b2(sc.beta.size());
        for (std::size_t r = 0; r < b2.size(); ++r) b2[r] = -sc.beta[r];
        scatter_rank2(s.K_spd.valuePtr(), a2.data(), b2.data(), 0);
    }
    subcell_projection(u, at, pattern, s, threads);
}

void VolumetricTerm::subcell_projection(const VectorXd& u, const LoadPoint& at, const TangentPattern& pattern,
                                        SystemState& s, int threads) const {
    // Per sub-cell: replace the internal term's D(A_L) by D(A_L - A_vol,L).
    const Index n = model_.n_cells(), n_nodes = model_.n_nodes();
    const std::vector<double> F = smoothed_deformation_gradients(model_.gradients, u);
    std::vector<double> alpha;
    if (at.activation && !at.activation->empty()) {
        alpha.resize(n);
        for (Index L = 0; L < n; ++L) alpha[L] = std::min(1.0, std::max(0.0, (*at.activation)[L]));
    }
    std::vector<double> A(81 * n);
    PointArrays in;
    in.F = F.data();
    in.N = model_.fibres.empty() ? nullptr : model_.fibres.data();
    in.alpha = alpha.empty() ? nullptr : alpha.data();
    in.n = n;
    ResponseArrays out;
    out.A = A.data();
    materials_.evaluate(model_.labels.data(), in, out, threads);
    std::vector<double> M(81 * n, 0.0);
    std::vector<char> changed(n, 0), full(n, 0), iso(n, 0);
    parallel_blocks(n, block_count(n, threads, 512), [&](int, Index lo, Index hi) {
        double D1[81], D2[81], Ai[81];
        for (Index L = lo; L < hi; ++L) {
            const RowKinematics kin = row_kinematics(model_.gradients, L, u);
            const double J = kin.J, K = cell_K_[L];
            const double a = K * (2.0 - 1.0 / J), b = -K * (J - 1.0) / J;
            const double* AL = &A[81 * L];
            for (int i = 0; i < 3; ++i)
                for (int Jx = 0; Jx < 3; ++Jx)
                    for (int k = 0; k < 3; ++k)
                        for (int Lx = 0; Lx < 3; ++Lx) {
                            const int q = 9 * (3 * i + Jx) + 3 * k + Lx;
                            Ai[q] = AL[q] - (a * kin.cof[3 * i + Jx] * kin.cof[3 * k + Lx] +
                                             b * kin.cof[3 * i + Lx] * kin.cof[3 * k + Jx]);
                        }
            full[L] = psd_correction(AL, D1) ? 1 : 0;
            iso[L] = psd_correction(Ai, D2) ? 1 : 0;
            if (!full[L] && !iso[L]) continue;
            changed[L] = 1;
            double* m = &M[81 * L];
            for (int q = 0; q < 81; ++q) m[q] = (iso[L] ? D2[q] : 0.0) - (full[L] ? D1[q] : 0.0);
        }
    });
    Index delta = 0;
    for (Index L = 0; L < n; ++L) delta += iso[L] - full[L];
    s.projected_cells += delta;
    const auto& g = model_.gradients;
    const auto& t = inc_[1];
    double* val = s.K_spd.valuePtr();
    const int blocks = block_count(n_nodes, threads, 256);
    parallel_blocks(n_nodes, blocks, [&](int, Index lo, Index hi) {
        std::vector<Index> pos;
        double C[27];
        for (Index Kn = lo; Kn < hi; ++Kn) {
            if ((Kn - lo) % 64 == 0 && interrupt_requested()) return;
            const Index deg = pattern.degree(Kn), col0 = pattern.column_start(Kn);
            for (auto e = t.ptr[Kn]; e < t.ptr[Kn + 1]; ++e) {
                const Index L = t.row[e];
                if (!changed[L]) continue;
                const double V = model_.volumes[L];
                const double* Am = &M[81 * L];
                const double* bc = &g.values[3 * t.entry[e]];
                for (int r = 0; r < 9; ++r)
                    for (int k = 0; k < 3; ++k)
                        C[3 * r + k] = V * (Am[9 * r + 3 * k] * bc[0] + Am[9 * r + 3 * k + 1] * bc[1] +
                                            Am[9 * r + 3 * k + 2] * bc[2]);
                row_positions(g, L, pattern, Kn, pos);
                const auto p0 = g.indptr[L];
                for (Index a = 0; a < static_cast<Index>(pos.size()); ++a) {
                    const double* b = &g.values[3 * (p0 + a)];
                    double* o = val + col0 + 3 * pos[a];
                    for (int k = 0; k < 3; ++k)
                        for (int i = 0; i < 3; ++i)
                            o[3 * k * deg + i] += b[0] * C[3 * (3 * i) + k] + b[1] * C[3 * (3 * i + 1) + k] +
                                                  b[2] * C[3 * (3 * i + 2) + k];
                }
            }
        }
    });
    check_interrupt("volumetric tangent assembly");
}

}  // namespace myoscale::mechanics
