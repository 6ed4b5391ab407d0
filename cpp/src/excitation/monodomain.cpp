// RK-Galerkin FitzHugh-Nagumo with rotated anisotropic conductivity
// (SPEC.md §1.5): parameters, triad, quadrature, assembly, zones.
// The time loop is in monodomain_run.cpp.
#include "myoscale/excitation/monodomain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::excitation {

const StructTable<MonodomainParameters>& monodomain_parameter_table() {
    static const StructTable<MonodomainParameters> table = [] {
        const std::string src = "SPEC.md §1.5 [A] (ref [149] values lost; anisotropy ratio 10)";
        StructTable<MonodomainParameters> t("monodomain",
                                            "fibre-frame conductivity D_loc = diag(d11, d22, d33) of the 3D FHN "
                                            "(c1 D in length^2/time)",
                                            src);
        t.add(&MonodomainParameters::d11, "d11", "1", "conductivity along the fibre (e1)", src, greater_than(0.0))
            .add(&MonodomainParameters::d22, "d22", "1", "conductivity across the fibre (e2)", src, greater_than(0.0))
            .add(&MonodomainParameters::d33, "d33", "1", "conductivity across the fibre (e3)", src, greater_than(0.0));
        return t;
    }();
    return table;
}

void validate(const MonodomainParameters& p) { monodomain_parameter_table().validate(p); }

void validate(const MonodomainAssemblyOptions& o) {
    if (o.gauss < 1 || o.gauss > 16)
        throw InputError("MonodomainAssemblyOptions.gauss = " + std::to_string(o.gauss) + " is outside [1, 16]");
    if (!(o.unit_tolerance > 0.0 && o.unit_tolerance < 0.5))
        throw InputError("MonodomainAssemblyOptions.unit_tolerance = " + format_number(o.unit_tolerance) +
                         " is outside (0, 0.5)");
}

void fibre_triad(const double* e1, double* e2, double* e3) {
    // the global axis least aligned with e1 (first one on ties)
    int a = 0;
    for (int i = 1; i < 3; ++i)
        if (std::abs(e1[i]) < std::abs(e1[a])) a = i;
    double ax[3] = {0.0, 0.0, 0.0};
    ax[a] = 1.0;
    double c[3] = {e1[1] * ax[2] - e1[2] * ax[1], e1[2] * ax[0] - e1[0] * ax[2], e1[0] * ax[1] - e1[1] * ax[0]};
    const double n = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    for (int i = 0; i < 3; ++i) e2[i] = c[i] / n;
    e3[0] = e1[1] * e2[2] - e1[2] * e2[1];
    e3[1] = e1[2] * e2[0] - e1[0] * e2[2];
    e3[2] = e1[0] * e2[1] - e1[1] * e2[0];
}

void rotated_conductivity(const MonodomainParameters& p, int dim, const double* e1, double* d) {
    if (dim == 1) {
        d[0] = p.d11;
        return;
    }
    if (dim == 2) {
        const double e2[2] = {-e1[1], e1[0]};
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) d[i * 2 + j] = p.d11 * e1[i] * e1[j] + p.d22 * e2[i] * e2[j];
        return;
    }
    double e2[3], e3[3];
    fibre_triad(e1, e2, e3);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            d[i * 3 + j] = p.d11 * e1[i] * e1[j] + p.d22 * e2[i] * e2[j] + p.d33 * e3[i] * e3[j];
}

void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
    if (n < 1) throw InputError("gauss_legendre: n must be >= 1, got " + std::to_string(n));
    x.assign(n, 0.0);
    w.assign(n, 0.0);
    const double pi = std::acos(-1.0);
    for (int i = 0; i < n; ++i) {
        double z = std::cos(pi * (i + 0.75) / (n + 0.5)), dp = 1.0;
        for (int it = 0; it < 100; ++it) {
            double p0 = 1.0, p1 = z;  // Legendre recurrence
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            if (n == 1) p0 = 1.0, p1 = z;
            dp = n * (z * p1 - p0) / (z * z - 1.0);
            const double dz = p1 / dp;
            z -= dz;
            if (std::abs(dz) < 1e-16) break;
        }
        {  // derivative at the converged root
            double p0 = 1.0, p1 = z;
            for (int k = 2; k <= n; ++k) {
                const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (z * p1 - p0) / (z * z - 1.0);
        }
        x[n - 1 - i] = z;
        w[n - 1 - i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    if (n == 1) x[0] = 0.0, w[0] = 2.0;
}

Csr32 to_csr32(const meshfree::CsrRows& c) {
    if (c.n_cols > std::numeric_limits<std::int32_t>::max())
        throw InputError("more nodes than 32-bit column indices hold (" + std::to_string(c.n_cols) + ")");
    Csr32 o;
    o.n_rows = c.n_rows;
    o.n_cols = c.n_cols;
    o.indptr = c.indptr;
    o.indices.assign(c.indices.begin(), c.indices.end());
    o.values.resize(c.indices.size());
    for (std::size_t k = 0; k < c.indices.size(); ++k) o.values[k] = c.values[k * c.width];
    return o;
}

double MonodomainSystem::memory_bytes() const {
    return 12.0 * block_values.size() + 8.0 * (block_entry_ptr.size() + block_weights.size()) +
           4.0 * (cell_nodes.size() + slot_position.size() + cell_block.size() + block_cells.size()) +
           4.0 * (tile_cells.size() + tile_nodes.size() + node_first_tile.size()) +
           8.0 * (tile_cell_ptr.size() + tile_node_ptr.size()) +
           4.0 * (stiffness_row_pattern.size() + stiffness_pattern_offsets.size()) +
           8.0 * stiffness_pattern_ptr.size() +
           8.0 * (cell_node_ptr.size() + quad_weights.size() + quad_points.size() + node_slot_ptr.size()) +
           12.0 * stiffness.nnz() + 8.0 * stiffness.indptr.size() + 8.0 * mass_values.size() +
           8.0 * lumped_mass.size() + 12.0 * psi_nodes.nnz() + 8.0 * nodes.size();
}

double MonodomainSystem::step_bytes() const {
    // every access the lumped step makes, cache-resident ones included (no write-allocate, as
    // STREAM). Per cell: its node list (gathering d), block index and position in its tile, W
    // read + written, its results added into F in place (read + write); per node: F read and
    // reset, K's values + column indices (with shared patterns: values + one pattern index) +
    // row pointer, d and M_L read, d' written and copied back (read + write), its entry of the
    // tile's node list. The shared blocks and patterns are read once per step (they stay in
    // cache: a few hundred KB on a grid; counted once).
    const double slots = static_cast<double>(cell_nodes.size());
    // slots: node index 4 + d 8 + F read 8 + F written 8
    const double k_bytes = stiffness_row_pattern.empty()
                               ? 12.0 * stiffness.nnz()
                               : 8.0 * stiffness.nnz() + 4.0 * n_nodes + 4.0 * stiffness_pattern_offsets.size();
    return 28.0 * slots + 8.0 * n_cells * 2 + 16.0 * n_quadrature + k_bytes + 8.0 * (n_nodes + 1) * 2 +
           8.0 * n_nodes * 5 + 16.0 * n_nodes + 4.0 * n_nodes + 12.0 * block_values.size() + 8.0 * block_weights.size();
}

namespace {

int ipow(int b, int e) {
    int r = 1;
    for (int i = 0; i < e; ++i) r *= b;
    return r;
}

/// Tensor Gauss points of the box [lo, hi] (dim), C order, appended to pts / wts.
void box_gauss(int dim, const double* lo, const double* hi, const std::vector<double>& gx,
               const std::vector<double>& gw, std::vector<double>& pts, std::vector<double>& wts) {
    const int g = static_cast<int>(gx.size());
    const int q = ipow(g, dim);
    for (int k = 0; k < q; ++k) {
        int rem = k;
        int idx[3] = {0, 0, 0};
        for (int i = dim - 1; i >= 0; --i) {
            idx[i] = rem % g;
            rem /= g;
        }
        double w = 1.0;
        for (int i = 0; i < dim; ++i) {
            const double h = 0.5 * (hi[i] - lo[i]);
            pts.push_back(lo[i] + h * (1.0 + gx[idx[i]]));
            w *= gw[idx[i]] * h;
        }
        wts.push_back(w);
    }
}

constexpr Index kBatchCells = 256;
constexpr Index kReservedBlocks = 64;  // shared Ψ blocks the first memory check allows for (a 3D grid needs 27)

/// Upper bound of the bytes of `blocks` shared Ψ blocks (all q x n_loc entries nonzero).
double psi_block_bytes(double blocks, int q, double n_loc) { return blocks * (q * n_loc * 12.0 + (q + 1) * 8.0 + q * 8.0); }

/// The cells' shared Ψ blocks: a cell's entries (point-major, local node order) join the block
/// they match within kPsiBlockTolerance (Ψ) and relatively (weights), or start a new one.
class BlockTable {
public:
    BlockTable(MonodomainSystem& s, int q) : s_(s), q_(q) { s_.block_entry_ptr.clear(); }

    /// Block of a cell given its entries row by row: ptr (q + 1, from 0), local indices, values, weights (q).
    std::int32_t add(Index nl, const std::vector<std::int64_t>& ptr, const std::vector<std::int32_t>& loc,
                     const std::vector<double>& val, const double* w) {
        std::uint64_t h = 1469598103934665603ull ^ static_cast<std::uint64_t>(nl);
        auto mix = [&](std::uint64_t x) { h = (h ^ x) * 1099511628211ull; };
        for (int k = 0; k <= q_; ++k) mix(static_cast<std::uint64_t>(ptr[k]));
        for (std::size_t e = 0; e < loc.size(); ++e) {
            mix(static_cast<std::uint64_t>(loc[e]));
            mix(static_cast<std::uint64_t>(std::llround(val[e] * 1048576.0)));  // 2^20 >> 1 / tolerance
        }
        auto& cands = buckets_[h];
        for (std::int32_t b : cands) {
            if (nl_[b] != nl) continue;
            const std::int64_t* bp = s_.block_entry_ptr.data() + static_cast<std::size_t>(b) * (q_ + 1);
            bool same = true;
            for (int k = 0; k <= q_ && same; ++k) same = bp[k] - bp[0] == ptr[k];
            for (std::size_t e = 0; e < loc.size() && same; ++e)
                same = s_.block_local[bp[0] + e] == loc[e] &&
                       std::abs(s_.block_values[bp[0] + e] - val[e]) <= kPsiBlockTolerance;
            for (int k = 0; k < q_ && same; ++k) {
                const double wb = s_.block_weights[static_cast<std::size_t>(b) * q_ + k];
                same = std::abs(wb - w[k]) <= kPsiBlockTolerance * std::abs(wb);
            }
            if (same) return b;
        }
        const auto b = static_cast<std::int32_t>(nl_.size());
        const auto e0 = static_cast<std::int64_t>(s_.block_values.size());
        for (int k = 0; k <= q_; ++k) s_.block_entry_ptr.push_back(e0 + ptr[k]);
        s_.block_local.insert(s_.block_local.end(), loc.begin(), loc.end());
        s_.block_values.insert(s_.block_values.end(), val.begin(), val.end());
        s_.block_weights.insert(s_.block_weights.end(), w, w + q_);
        nl_.push_back(nl);
        cands.push_back(b);
        return b;
    }
    Index size() const { return static_cast<Index>(nl_.size()); }

private:
    MonodomainSystem& s_;
    int q_;
    std::vector<Index> nl_;
    std::unordered_map<std::uint64_t, std::vector<std::int32_t>> buckets_;
};

/// Lower Cholesky factor of the small SPD matrix d (dim x dim, row-major).
Eigen::MatrixXd small_cholesky(const double* d, int dim) {
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(dim, dim);
    for (int j = 0; j < dim; ++j) {
        double s = d[j * dim + j];
        for (int k = 0; k < j; ++k) s -= L(j, k) * L(j, k);
        if (!(s > 0.0)) throw InputError("the conductivity D is not positive definite (check d11, d22, d33)");
        L(j, j) = std::sqrt(s);
        for (int i = j + 1; i < dim; ++i) {
            double t = d[i * dim + j];
            for (int k = 0; k < j; ++k) t -= L(i, k) * L(j, k);
            L(i, j) = t / L(j, j);
        }
    }
    return L;
}

}  // namespace

double monodomain_memory_bytes(const meshfree::ReproducingKernel& rk, Index n_cells, const MonodomainAssemblyOptions& o) {
    const int dim = rk.dim();
    const Index n = rk.n_nodes();
    // nodes covering a point: evaluate at the centre of the node cloud's first node's neighbourhood
    const double* x0 = rk.nodes().data();
    const auto c = rk.evaluate(x0, 1, false, 1);
    const double at_point = std::max<double>(1.0, static_cast<double>(c.nnz()));
    const double n_loc = at_point * std::pow(2.0, dim);
    const double q = std::pow(static_cast<double>(o.gauss), dim);
    const double row = n_loc * std::pow(1.75, dim);
    const double per_cell = n_loc * (4.0 + 4.0) + 8.0 * 3 + 4.0 + q * 8.0 * (2.0 + dim);
    const double batch = kBatchCells * (q * n_loc * 8.0 * (2.0 + dim) + n_loc * n_loc * 8.0 * 2.0);
    return n_cells * per_cell + n * row * (12.0 + (o.mass == MassKind::Consistent ? 8.0 : 0.0)) +
           n * (at_point * 12.0 + 8.0 * (4.0 + dim) + 12.0) + batch + 4.0 * n * block_count(n, o.threads, 256) +
           psi_block_bytes(std::min<double>(n_cells, kReservedBlocks), q, n_loc);
}

namespace {

/// Items 0..n-1 with int32 keys (key(i, out) fills out): one id per distinct key, the keys once.
/// Gives up (clears ids) beyond max_patterns distinct keys.
template <class KeyFn>
void share_patterns(Index n, Index max_patterns, KeyFn key, std::vector<std::int32_t>& ids,
                    std::vector<std::int64_t>& ptr, std::vector<std::int32_t>& offsets) {
    std::map<std::vector<std::int32_t>, std::int32_t> seen;
    std::vector<std::int32_t> k;
    ids.resize(n);
    ptr.assign(1, 0);
    offsets.clear();
    for (Index i = 0; i < n; ++i) {
        k.clear();
        key(i, k);
        auto it = seen.find(k);
        if (it == seen.end()) {
            if (static_cast<Index>(seen.size()) >= max_patterns) {
                std::vector<std::int32_t>().swap(ids);
                ptr.clear();
                std::vector<std::int32_t>().swap(offsets);
                return;
            }
            it = seen.emplace(k, static_cast<std::int32_t>(seen.size())).first;
            offsets.insert(offsets.end(), k.begin(), k.end());
            ptr.push_back(static_cast<std::int64_t>(offsets.size()));
        }
        ids[i] = it->second;
    }
}

/// The column patterns of K's rows (MonodomainSystem::stiffness_row_pattern): shared when at most
/// max(64, N/16) distinct ones exist. (The cells' node lists and result positions were tried the
/// same way: the positions differ from cell to cell near every boundary plane, so a 3D grid has
/// more patterns than the limit.)
void build_index_patterns(MonodomainSystem& s) {
    const Csr32& K = s.stiffness;
    share_patterns(s.n_nodes, std::max<Index>(64, s.n_nodes / 16),
                   [&](Index I, std::vector<std::int32_t>& k) {
                       for (auto e = K.indptr[I]; e < K.indptr[I + 1]; ++e)
                           k.push_back(K.indices[e] - static_cast<std::int32_t>(I));
                   },
                   s.stiffness_row_pattern, s.stiffness_pattern_ptr, s.stiffness_pattern_offsets);
}

/// Tiles of the lumped step: consecutive cell ranges (block-grouped inside, by a stable counting
/// sort), and per tile the nodes whose last cell (in cell order) lies in it.
void build_step_tiles(MonodomainSystem& s) {
    const Index C = s.n_cells, N = s.n_nodes;
    const Index T = std::max<Index>(1, (C + kStepTileCells - 1) / kStepTileCells);
    const Index U = s.n_blocks();
    s.tile_cell_ptr.assign(T + 1, 0);
    s.tile_cells.resize(C);
    std::vector<std::int64_t> start(U + 1);
    for (Index t = 0; t < T; ++t) {
        const Index c0 = t * kStepTileCells, c1 = std::min(C, c0 + kStepTileCells);
        std::fill(start.begin(), start.end(), 0);
        for (Index c = c0; c < c1; ++c) ++start[s.cell_block[c] + 1];
        for (Index b = 0; b < U; ++b) start[b + 1] += start[b];
        for (Index c = c0; c < c1; ++c) s.tile_cells[c0 + start[s.cell_block[c]]++] = static_cast<std::int32_t>(c);
        s.tile_cell_ptr[t + 1] = c1;
    }
    std::vector<std::int32_t> last(N, -1);
    s.node_first_tile.assign(N, -1);
    for (Index c = 0; c < C; ++c)
        for (auto j = s.cell_node_ptr[c]; j < s.cell_node_ptr[c + 1]; ++j) {
            const auto I = s.cell_nodes[j];
            const auto t = static_cast<std::int32_t>(c / kStepTileCells);
            if (s.node_first_tile[I] < 0) s.node_first_tile[I] = t;
            last[I] = t;
        }
    s.tile_node_ptr.assign(T + 1, 0);
    for (Index I = 0; I < N; ++I) ++s.tile_node_ptr[std::max(0, last[I]) + 1];  // (every node has mass: a cell)
    for (Index t = 0; t < T; ++t) s.tile_node_ptr[t + 1] += s.tile_node_ptr[t];
    s.tile_nodes.resize(N);
    std::vector<std::int64_t> fill(s.tile_node_ptr.begin(), s.tile_node_ptr.end() - 1);
    for (Index I = 0; I < N; ++I) s.tile_nodes[fill[std::max(0, last[I])]++] = static_cast<std::int32_t>(I);
}

}  // namespace

MonodomainSystem assemble_monodomain(const meshfree::ReproducingKernel& rk, const double* cell_lo,
                                     const double* cell_hi, Index n_cells, const double* fibres,
                                     Index n_fibre_rows, const MonodomainParameters& D,
                                     const MonodomainAssemblyOptions& o) {
    validate(D);
    validate(o);
    const int dim = rk.dim();
    const Index N = rk.n_nodes();
    if (n_cells < 1) throw InputError("cells: at least one integration cell is needed");
    if (N > std::numeric_limits<std::int32_t>::max()) throw InputError("too many nodes for 32-bit indices");
    for (Index c = 0; c < n_cells; ++c)
        for (int i = 0; i < dim; ++i) {
            const double a = cell_lo[c * dim + i], b = cell_hi[c * dim + i];
            if (!(std::isfinite(a) && std::isfinite(b) && a < b))
                throw InputError("cell " + std::to_string(c) + ": cell_lo must be < cell_hi (finite) in every "
                                 "direction, got [" + format_number(a) + ", " + format_number(b) + "] in direction " +
                                 std::to_string(i));
        }
    std::vector<double> gx, gw;
    gauss_legendre(o.gauss, gx, gw);
    const int q = ipow(o.gauss, dim);
    const Index Q = n_cells * q;
    const bool at_quad = o.fibres_at == FibreLocation::Quadrature;
    if (dim > 1) {
        const Index want = at_quad ? Q : N;
        if (fibres == nullptr || n_fibre_rows != want)
            throw InputError(std::string("fibres must have one row per ") + (at_quad ? "quadrature point (" : "node (") +
                             std::to_string(want) + "), got " + std::to_string(fibres ? n_fibre_rows : 0));
        for (Index r = 0; r < n_fibre_rows; ++r) {
            double s = 0.0;
            for (int i = 0; i < dim; ++i) s += fibres[r * dim + i] * fibres[r * dim + i];
            const double nrm = std::sqrt(s);
            if (!(std::abs(nrm - 1.0) <= o.unit_tolerance))
                throw InputError("fibres[" + std::to_string(r) + "] must be a unit vector, got norm " +
                                 format_number(nrm) + (nrm == 0.0 ? " (a zero vector has no direction)" : ""));
        }
    }
    require_memory("monodomain assembly of " + std::to_string(N) + " nodes, " + std::to_string(n_cells) + " cells",
                   monodomain_memory_bytes(rk, n_cells, o));

    MonodomainSystem s;
    s.dim = dim;
    s.n_nodes = N;
    s.n_cells = n_cells;
    s.n_quadrature = Q;
    s.points_per_cell = q;
    s.consistent = o.mass == MassKind::Consistent;
    s.nodes = rk.nodes();
    s.cell_node_ptr.assign(1, 0);
    s.cell_block.reserve(n_cells);
    s.quad_weights.reserve(Q);
    s.quad_points.reserve(Q * dim);
    s.lumped_mass = VectorXd::Zero(N);
    const int threads = o.threads;

    // ---- pass 1: Ψ at the quadrature points -> node lists, shared blocks, lumped mass
    BlockTable table(s, q);
    double reserved_blocks = std::min<double>(n_cells, kReservedBlocks);
    std::vector<std::int64_t> eptr_row(q + 1);
    std::vector<std::int32_t> eloc;
    std::vector<double> eval;
    std::vector<std::pair<std::int32_t, double>> row;
    for (Index c0 = 0; c0 < n_cells; c0 += kBatchCells) {
        check_interrupt("monodomain assembly");
        const Index c1 = std::min(n_cells, c0 + kBatchCells);
        const std::size_t p0 = s.quad_weights.size();
        for (Index c = c0; c < c1; ++c)
            box_gauss(dim, cell_lo + c * dim, cell_hi + c * dim, gx, gw, s.quad_points, s.quad_weights);
        const auto psi = rk.evaluate(s.quad_points.data() + p0 * dim, (c1 - c0) * q, false, threads);
        for (Index c = c0; c < c1; ++c) {
            const Index r0 = (c - c0) * q;
            std::vector<std::int32_t> loc;
            for (Index r = r0; r < r0 + q; ++r)
                for (auto k = psi.indptr[r]; k < psi.indptr[r + 1]; ++k) loc.push_back(static_cast<std::int32_t>(psi.indices[k]));
            std::sort(loc.begin(), loc.end());
            loc.erase(std::unique(loc.begin(), loc.end()), loc.end());
            const Index nl = static_cast<Index>(loc.size());
            eloc.clear();
            eval.clear();
            eptr_row[0] = 0;
            for (Index r = r0; r < r0 + q; ++r) {
                const double w = s.quad_weights[p0 + r];
                row.clear();
                for (auto k = psi.indptr[r]; k < psi.indptr[r + 1]; ++k) {
                    const auto a = static_cast<std::int32_t>(std::lower_bound(loc.begin(), loc.end(), psi.indices[k]) - loc.begin());
                    if (std::abs(psi.values[k]) > kPsiBlockDrop) row.emplace_back(a, psi.values[k]);
                    s.lumped_mass[psi.indices[k]] += w * psi.values[k];
                }
                std::sort(row.begin(), row.end());
                for (const auto& [a, val] : row) {
                    eloc.push_back(a);
                    eval.push_back(val);
                }
                eptr_row[r - r0 + 1] = static_cast<std::int64_t>(eloc.size());
            }
            s.cell_block.push_back(table.add(nl, eptr_row, eloc, eval, s.quad_weights.data() + p0 + r0));
            if (table.size() > reserved_blocks) {  // more distinct cells than reserved: check again before growing
                reserved_blocks = std::min<double>(n_cells, 2.0 * reserved_blocks);
                require_memory("monodomain assembly of " + std::to_string(N) + " nodes, " + std::to_string(n_cells) +
                                   " cells (" + format_number(reserved_blocks) + " distinct cells)",
                               monodomain_memory_bytes(rk, n_cells, o) +
                                   psi_block_bytes(reserved_blocks - std::min<double>(n_cells, kReservedBlocks), q,
                                                   static_cast<double>(nl)));
            }
            s.cell_nodes.insert(s.cell_nodes.end(), loc.begin(), loc.end());
            s.cell_node_ptr.push_back(static_cast<std::int64_t>(s.cell_nodes.size()));
        }
    }
    // the cells grouped by block (counting sort: cell order within a block)
    {
        std::vector<std::int64_t> start(table.size() + 1, 0);
        for (auto b : s.cell_block) ++start[b + 1];
        for (Index b = 0; b < table.size(); ++b) start[b + 1] += start[b];
        s.block_cells.resize(n_cells);
        for (Index c = 0; c < n_cells; ++c) s.block_cells[start[s.cell_block[c]]++] = static_cast<std::int32_t>(c);
    }
    if (s.cell_nodes.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
        throw InputError("too many cell-node pairs for 32-bit slots (" + std::to_string(s.cell_nodes.size()) + ")");
    for (Index I = 0; I < N; ++I)
        if (!(s.lumped_mass[I] > 0.0))
            throw InputError(meshfree::describe_point("node", I, s.nodes.data() + I * dim, dim) +
                             " has no positive mass (row sum " + format_number(s.lumped_mass[I]) +
                             "): the integration cells do not cover its support");

    // ---- node -> slots (counting sort; slots in cell order)
    s.node_slot_ptr.assign(N + 1, 0);
    for (auto I : s.cell_nodes) ++s.node_slot_ptr[I + 1];
    for (Index I = 0; I < N; ++I) s.node_slot_ptr[I + 1] += s.node_slot_ptr[I];
    std::vector<std::int32_t> node_slots(s.cell_nodes.size());  // per node its slots in the cell_nodes layout
    {
        std::vector<std::int64_t> fill(s.node_slot_ptr.begin(), s.node_slot_ptr.end() - 1);
        for (std::size_t k = 0; k < s.cell_nodes.size(); ++k) node_slots[fill[s.cell_nodes[k]]++] = static_cast<std::int32_t>(k);
    }
    auto slot_cell = [&](std::int64_t slot) {
        return static_cast<Index>(std::upper_bound(s.cell_node_ptr.begin(), s.cell_node_ptr.end(), slot) -
                                  s.cell_node_ptr.begin() - 1);
    };

    // ---- the pattern of K (and M): rows = union of the node lists of the cells covering the node
    Csr32& K = s.stiffness;
    K.n_rows = K.n_cols = N;
    K.indptr.assign(N + 1, 0);
    {
        const int T = block_count(N, threads, 256);
        std::vector<std::vector<std::int32_t>> rows_idx(T);
        std::vector<std::vector<std::int64_t>> rows_cnt(T);
        parallel_blocks(N, T, [&](int t, Index r0, Index r1) {
            std::vector<std::int32_t> buf;
            std::vector<std::int32_t> seen(N, -1);  // seen[J] == I: J is already in row I (no sort of duplicates)
            for (Index I = r0; I < r1; ++I) {
                if ((I - r0) % 256 == 0 && interrupt_requested()) return;
                buf.clear();
                for (auto k = s.node_slot_ptr[I]; k < s.node_slot_ptr[I + 1]; ++k) {
                    const Index c = slot_cell(node_slots[k]);
                    for (auto j = s.cell_node_ptr[c]; j < s.cell_node_ptr[c + 1]; ++j) {
                        const std::int32_t J = s.cell_nodes[j];
                        if (seen[J] != static_cast<std::int32_t>(I)) {
                            seen[J] = static_cast<std::int32_t>(I);
                            buf.push_back(J);
                        }
                    }
                }
                std::sort(buf.begin(), buf.end());
                rows_idx[t].insert(rows_idx[t].end(), buf.begin(), buf.end());
                rows_cnt[t].push_back(static_cast<std::int64_t>(buf.size()));
            }
        });
        check_interrupt("monodomain assembly");
        Index r = 0;
        for (int t = 0; t < T; ++t)
            for (auto cnt : rows_cnt[t]) { K.indptr[r + 1] = K.indptr[r] + cnt; ++r; }
        K.indices.reserve(K.indptr[N]);
        for (auto& v : rows_idx) { K.indices.insert(K.indices.end(), v.begin(), v.end()); std::vector<std::int32_t>().swap(v); }
    }
    // the per-cell results go to node-major positions: node I's at [node_slot_ptr[I], node_slot_ptr[I+1])
    s.slot_position.resize(node_slots.size());
    for (std::size_t k = 0; k < node_slots.size(); ++k) s.slot_position[node_slots[k]] = static_cast<std::int32_t>(k);
    std::vector<std::int32_t>().swap(node_slots);
    K.values.assign(K.indices.size(), 0.0);
    if (s.consistent) s.mass_values.assign(K.indices.size(), 0.0);

    // ---- pass 2: gradients -> element matrices -> scatter (rows owned by threads: deterministic)
    for (Index c0 = 0; c0 < n_cells; c0 += kBatchCells) {
        check_interrupt("monodomain assembly");
        const Index c1 = std::min(n_cells, c0 + kBatchCells);
        const Index nb = c1 - c0;
        const auto gr = rk.evaluate(s.quad_points.data() + c0 * q * dim, nb * q, true, threads);
        const int width = gr.width;
        std::vector<std::int64_t> eptr(nb + 1, 0);
        for (Index c = c0; c < c1; ++c) {
            const Index nl = s.cell_node_ptr[c + 1] - s.cell_node_ptr[c];
            eptr[c - c0 + 1] = eptr[c - c0] + nl * nl;
        }
        std::vector<double> ke(eptr[nb]), me(s.consistent ? eptr[nb] : 0);
        const int TB = block_count(nb, threads, 8);
        parallel_blocks(nb, TB, [&](int, Index b0, Index b1) {
            std::vector<std::int32_t> nz;  // per Gauss point the local columns it sees (sorted)
            std::vector<Index> nz_ptr;
            for (Index b = b0; b < b1; ++b) {
                const Index c = c0 + b;
                const std::int32_t* loc = s.cell_nodes.data() + s.cell_node_ptr[c];
                const Index nl = s.cell_node_ptr[c + 1] - s.cell_node_ptr[c];
                RowMatrixXd A = RowMatrixXd::Zero(q * dim, nl);
                nz_ptr.assign(1, 0);
                nz.clear();
                for (int k = 0; k < q; ++k) {
                    const Index r = b * q + k;
                    const Index qi = c * q + k;
                    const double w = s.quad_weights[qi];
                    // local gradients
                    RowMatrixXd G = RowMatrixXd::Zero(dim, nl);
                    double e[3] = {0.0, 0.0, 0.0};
                    for (auto j = gr.indptr[r]; j < gr.indptr[r + 1]; ++j) {
                        const Index a = std::lower_bound(loc, loc + nl, static_cast<std::int32_t>(gr.indices[j])) - loc;
                        nz.push_back(static_cast<std::int32_t>(a));
                        for (int i = 0; i < dim; ++i) G(i, a) = gr.values[j * width + 1 + i];
                        if (dim > 1 && !at_quad)
                            for (int i = 0; i < dim; ++i) e[i] += gr.values[j * width] * fibres[gr.indices[j] * dim + i];
                    }
                    double Dm[9] = {0.0};
                    if (dim == 1) {
                        Dm[0] = D.d11;
                    } else {
                        if (at_quad)
                            for (int i = 0; i < dim; ++i) e[i] = fibres[qi * dim + i];
                        double nrm = 0.0;
                        for (int i = 0; i < dim; ++i) nrm += e[i] * e[i];
                        nrm = std::sqrt(nrm);
                        if (!(nrm > 1e-8))
                            throw InputError("the fibre field interpolated at quadrature point " + std::to_string(qi) +
                                             " (cell " + std::to_string(c) + ") vanishes: neighbouring fibre vectors "
                                             "cancel (give them a consistent sign)");
                        for (int i = 0; i < dim; ++i) e[i] /= nrm;
                        rotated_conductivity(D, dim, e, Dm);
                    }
                    // D = L L^T (Cholesky of a small SPD matrix), A rows = sqrt(w) L^T G
                    const Eigen::MatrixXd L = small_cholesky(Dm, dim);
                    A.middleRows(k * dim, dim) = std::sqrt(w) * (L.transpose() * G);
                    std::sort(nz.begin() + nz_ptr.back(), nz.end());
                    nz_ptr.push_back(static_cast<Index>(nz.size()));
                }
                // Ke = A^T A summed over the rows of A in order, as the plain product does, but only
                // over the columns a Gauss point sees (the other entries of its rows are exact
                // zeros: adding their products changes no bit) and for the upper triangle (the
                // lower is the same products: a b = b a), so K is bit for bit the product's
                double* Ke = ke.data() + eptr[b];
                std::fill(Ke, Ke + nl * nl, 0.0);
                for (int k = 0; k < q; ++k) {
                    const std::int32_t* cols = nz.data() + nz_ptr[k];
                    const Index m = nz_ptr[k + 1] - nz_ptr[k];
                    for (int i = 0; i < dim; ++i) {
                        const double* row = A.data() + (k * dim + i) * nl;
                        for (Index u = 0; u < m; ++u) {
                            const double au = row[cols[u]];
                            double* kr = Ke + cols[u] * nl;
                            for (Index t = u; t < m; ++t) kr[cols[t]] += au * row[cols[t]];
                        }
                    }
                }
                for (Index a = 0; a < nl; ++a)
                    for (Index bb = 0; bb < a; ++bb) Ke[a * nl + bb] = Ke[bb * nl + a];
                if (s.consistent) {  // Me_ab = sum_k B_ka (w_k B_kb), over the block's nonzeros (in k order)
                    const std::int64_t* bp = s.block_entry_ptr.data() + static_cast<std::size_t>(s.cell_block[c]) * (q + 1);
                    const double* wq = s.quad_weights.data() + c * q;
                    double* Me = me.data() + eptr[b];
                    std::fill(Me, Me + nl * nl, 0.0);
                    for (int k = 0; k < q; ++k)
                        for (auto e = bp[k]; e < bp[k + 1]; ++e) {
                            const double ba = s.block_values[e];
                            double* mr = Me + s.block_local[e] * nl;
                            for (auto f = bp[k]; f < bp[k + 1]; ++f)
                                mr[s.block_local[f]] += ba * (wq[k] * s.block_values[f]);
                        }
                }
            }
        });
        const int TR = block_count(N, threads, 1024);
        parallel_blocks(N, TR, [&](int, Index r0, Index r1) {
            for (Index c = c0; c < c1; ++c) {
                const std::int32_t* loc = s.cell_nodes.data() + s.cell_node_ptr[c];
                const Index nl = s.cell_node_ptr[c + 1] - s.cell_node_ptr[c];
                for (Index a = 0; a < nl; ++a) {
                    const Index I = loc[a];
                    if (I < r0 || I >= r1) continue;
                    auto p = K.indptr[I];
                    const double* kr = ke.data() + eptr[c - c0] + a * nl;
                    const double* mr = s.consistent ? me.data() + eptr[c - c0] + a * nl : nullptr;
                    for (Index b = 0; b < nl; ++b) {
                        while (K.indices[p] < loc[b]) ++p;
                        K.values[p] += kr[b];
                        if (mr) s.mass_values[p] += mr[b];
                    }
                }
            }
        });
    }
    // drop the couplings that are exactly zero (nodes of one cell list whose supports only touch:
    // no Gauss point sees both): the products skip only exact zeros, so K d is unchanged
    {
        std::int64_t out = 0, begin = 0;
        for (Index I = 0; I < N; ++I) {
            const std::int64_t end = K.indptr[I + 1];
            for (auto k = begin; k < end; ++k)
                if (K.values[k] != 0.0 || (s.consistent && s.mass_values[k] != 0.0) || K.indices[k] == I) {
                    K.indices[out] = K.indices[k];
                    K.values[out] = K.values[k];
                    if (s.consistent) s.mass_values[out] = s.mass_values[k];
                    ++out;
                }
            begin = end;
            K.indptr[I + 1] = out;
        }
        K.indices.resize(out);
        K.indices.shrink_to_fit();
        K.values.resize(out);
        K.values.shrink_to_fit();
        if (s.consistent) {
            s.mass_values.resize(out);
            s.mass_values.shrink_to_fit();
        }
    }
    // Ψ at the nodes: V^h(x_I)
    s.psi_nodes = to_csr32(rk.evaluate(s.nodes.data(), N, false, threads));
    build_step_tiles(s);
    build_index_patterns(s);
    return s;
}

std::vector<Index> zone_node_counts(const MonodomainSystem& s, const std::vector<StimulusZone>& zones) {
    const int dim = s.dim;
    std::vector<Index> counts(zones.size(), 0);
    for (std::size_t z = 0; z < zones.size(); ++z) {
        const StimulusZone& zn = zones[z];
        for (Index I = 0; I < s.n_nodes; ++I) {
            const double* x = s.nodes.data() + I * dim;
            bool in = true;
            if (zn.shape == ZoneShape::Box) {
                for (int i = 0; i < dim; ++i) in = in && x[i] >= zn.lo[i] && x[i] <= zn.hi[i];
            } else {
                double r2 = 0.0;
                for (int i = 0; i < dim; ++i) r2 += (x[i] - zn.center[i]) * (x[i] - zn.center[i]);
                in = r2 <= zn.radius * zn.radius;
            }
            counts[z] += in ? 1 : 0;
        }
    }
    return counts;
}

Csr32 zone_loads(const meshfree::ReproducingKernel& rk, const MonodomainSystem& s, const double* cell_lo,
                 const double* cell_hi, const std::vector<StimulusZone>& zones, int zone_gauss, int threads) {
    const int dim = s.dim;
    if (zone_gauss < 1 || zone_gauss > 16)
        throw InputError("zone_gauss = " + std::to_string(zone_gauss) + " is outside [1, 16]");
    for (std::size_t z = 0; z < zones.size(); ++z) {
        const StimulusZone& zn = zones[z];
        const std::string name = "zones[" + std::to_string(z) + "]";
        if (zn.shape == ZoneShape::Box) {
            if (static_cast<int>(zn.lo.size()) != dim || static_cast<int>(zn.hi.size()) != dim)
                throw InputError(name + ": a box zone needs lo and hi with " + std::to_string(dim) + " entries each");
            for (int i = 0; i < dim; ++i)
                if (!(zn.lo[i] <= zn.hi[i]) || std::isnan(zn.lo[i]) || std::isnan(zn.hi[i]))
                    throw InputError(name + ": lo must be <= hi in every direction");
        } else {
            if (static_cast<int>(zn.center.size()) != dim)
                throw InputError(name + ": a ball zone needs a centre with " + std::to_string(dim) + " entries");
            for (double c : zn.center)
                if (!std::isfinite(c)) throw InputError(name + ": the centre must be finite");
            if (!(std::isfinite(zn.radius) && zn.radius > 0.0))
                throw InputError(name + ": radius must be finite and > 0, got " + format_number(zn.radius));
        }
    }
    const auto counts = zone_node_counts(s, zones);
    for (std::size_t z = 0; z < zones.size(); ++z)
        if (counts[z] == 0)
            throw InputError("zones[" + std::to_string(z) + "] contains no node: move or enlarge it (the radius r_s "
                             "or the slab width)");
    std::vector<double> gx, gw;
    gauss_legendre(zone_gauss, gx, gw);
    Csr32 out;
    out.n_rows = static_cast<Index>(zones.size());
    out.n_cols = s.n_nodes;
    out.indptr.assign(1, 0);
    std::vector<double> dense(s.n_nodes);
    for (std::size_t z = 0; z < zones.size(); ++z) {
        check_interrupt("monodomain zone quadrature");
        const StimulusZone& zn = zones[z];
        double bl[3], bh[3];
        for (int i = 0; i < dim; ++i) {
            bl[i] = zn.shape == ZoneShape::Box ? zn.lo[i] : zn.center[i] - zn.radius;
            bh[i] = zn.shape == ZoneShape::Box ? zn.hi[i] : zn.center[i] + zn.radius;
        }
        std::vector<double> pts, wts;
        for (Index c = 0; c < s.n_cells; ++c) {
            double lo[3], hi[3];
            bool hit = true;
            for (int i = 0; i < dim; ++i) {
                lo[i] = std::max(bl[i], cell_lo[c * dim + i]);
                hi[i] = std::min(bh[i], cell_hi[c * dim + i]);
                hit = hit && lo[i] < hi[i];
            }
            if (!hit) continue;
            const std::size_t k0 = wts.size();
            box_gauss(dim, lo, hi, gx, gw, pts, wts);
            if (zn.shape == ZoneShape::Ball)
                for (std::size_t k = k0; k < wts.size(); ++k) {
                    double r2 = 0.0;
                    for (int i = 0; i < dim; ++i) r2 += (pts[k * dim + i] - zn.center[i]) * (pts[k * dim + i] - zn.center[i]);
                    if (r2 > zn.radius * zn.radius) wts[k] = 0.0;
                }
        }
        std::fill(dense.begin(), dense.end(), 0.0);
        if (!wts.empty()) {
            const auto psi = rk.evaluate(pts.data(), static_cast<Index>(wts.size()), false, threads);
            for (Index r = 0; r < psi.n_rows; ++r)
                for (auto k = psi.indptr[r]; k < psi.indptr[r + 1]; ++k) dense[psi.indices[k]] += wts[r] * psi.values[k];
        }
        for (Index I = 0; I < s.n_nodes; ++I)
            if (dense[I] != 0.0) {
                out.indices.push_back(static_cast<std::int32_t>(I));
                out.values.push_back(dense[I]);
            }
        if (out.indices.size() == static_cast<std::size_t>(out.indptr.back()))
            throw InputError("zones[" + std::to_string(z) + "] does not overlap the integration cells (zero measure)");
        out.indptr.push_back(static_cast<std::int64_t>(out.indices.size()));
    }
    return out;
}

}  // namespace myoscale::excitation
