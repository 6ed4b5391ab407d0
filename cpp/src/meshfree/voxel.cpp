// Masked SCNI box cells and the neighbourhood-pattern cache; see voxel.hpp
// (SPEC.md §7.3, §9.1).
#include "myoscale/meshfree/voxel.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <string>
#include <stdexcept>
#include <unordered_map>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/meshfree/rk_evaluator.hpp"

namespace myoscale::meshfree {

namespace {

using Coord = std::array<Index, 3>;

/// Voxel geometry: C-order strides, clipped cell extents, face planes, and the
/// Gauss points of a cell's face (one definition for the face list and the
/// pattern representatives, so both see the same points).
struct Geometry {
    const BoxGrid& g;
    int D;
    Coord n{{1, 1, 1}}, stride{{0, 0, 0}};
    std::vector<double> gx, gw;

    Geometry(const BoxGrid& grid, int n_gauss) : g(grid), D(grid.dim) {
        for (int i = 0; i < D; ++i) n[i] = g.shape[i];
        stride = {n[1] * n[2], n[2], 1};
        gauss_legendre(n_gauss, gx, gw);
    }
    Index voxels() const { return n[0] * n[1] * n[2]; }
    int per_face() const { return D == 1 ? 1 : (D == 2 ? static_cast<int>(gx.size()) : static_cast<int>(gx.size() * gx.size())); }
    Coord coords(Index v) const { return {v / stride[0], (v / stride[1]) % n[1], v % n[2]}; }
    double centre(int j, Index c) const { return g.origin[j] + c * g.spacing[j]; }
    /// Cell extent of voxel index c in direction j, clipped to the image's box of voxel centres.
    void extent(int j, Index c, double& lo, double& hi) const {
        const double x = centre(j, c);
        lo = c == 0 ? x : x - 0.5 * g.spacing[j];
        hi = c == n[j] - 1 ? x : x + 0.5 * g.spacing[j];
    }
    double volume(const Coord& c) const {
        double v = 1.0;
        for (int j = 0; j < D; ++j) {
            double lo, hi;
            extent(j, c[j], lo, hi);
            v *= hi - lo;
        }
        return v;
    }
    /// The plane of c's face normal to k: the +k face between voxels c and c+1 is
    /// centre(c) + s/2 (the -k face of c+1 uses the same expression); image edges clip.
    double plane(int k, Index c, bool high) const {
        if (high) return c == n[k] - 1 ? centre(k, c) : centre(k, c) + 0.5 * g.spacing[k];
        return c == 0 ? centre(k, c) : centre(k, c - 1) + 0.5 * g.spacing[k];
    }
    /// emit(x, normal, weight) for each Gauss point of c's face normal to k on the
    /// high (+k, normal +e_k) or low (-k, normal -e_k) side.
    template <class F>
    void face(const Coord& c, int k, bool high, F&& emit) const {
        const int t1 = (k + 1) % D, t2 = (k + 2) % D;
        double lo1 = 0, hi1 = 0, lo2 = 0, hi2 = 0;
        if (D >= 2) extent(t1, c[t1], lo1, hi1);
        if (D >= 3) extent(t2, c[t2], lo2, hi2);
        const int m1 = D >= 2 ? static_cast<int>(gx.size()) : 1, m2 = D >= 3 ? static_cast<int>(gx.size()) : 1;
        for (int a = 0; a < m1; ++a)
            for (int b = 0; b < m2; ++b) {
                double x[3] = {0, 0, 0}, nrm[3] = {0, 0, 0};
                double w = 1.0;
                x[k] = plane(k, c[k], high);
                nrm[k] = high ? 1.0 : -1.0;
                if (D >= 2) {
                    x[t1] = 0.5 * (lo1 + hi1) + 0.5 * (hi1 - lo1) * gx[a];
                    w *= 0.5 * (hi1 - lo1) * gw[a];
                }
                if (D >= 3) {
                    x[t2] = 0.5 * (lo2 + hi2) + 0.5 * (hi2 - lo2) * gx[b];
                    w *= 0.5 * (hi2 - lo2) * gw[b];
                }
                emit(x, nrm, w);
            }
    }
};

}  // namespace

Index validate(const VoxelMask& m) {
    const BoxGrid& g = m.grid;
    const int D = g.dim;
    if (D < 1 || D > 3) throw InputError("box cells: dim must be 1, 2 or 3, got " + std::to_string(D));
    double voxels = 1.0;
    for (int i = 0; i < D; ++i) {
        if (g.shape[i] < 2)
            throw InputError("box cells: the grid needs at least 2 nodes per direction, got " +
                             std::to_string(g.shape[i]) + " in direction " + std::to_string(i));
        require_positive("grid spacing", g.spacing[i]);
        require_finite("grid origin", g.origin[i]);
        voxels *= static_cast<double>(g.shape[i]);
    }
    if (static_cast<double>(m.mask.size()) != voxels)
        throw InputError("voxel mask: " + std::to_string(m.mask.size()) + " entries for a grid of " +
                         format_number(voxels) + " voxels");
    const Index n = static_cast<Index>(std::count_if(m.mask.begin(), m.mask.end(), [](std::uint8_t b) { return b != 0; }));
    if (n == 0) throw InputError("voxel mask: no voxel is a node (the mask is empty)");
    return n;
}

std::vector<std::int64_t> voxel_node_numbers(const VoxelMask& m) {
    std::vector<std::int64_t> node(m.mask.size(), -1);
    std::int64_t k = 0;
    for (std::size_t v = 0; v < m.mask.size(); ++v)
        if (m.mask[v]) node[v] = k++;
    return node;
}

CellFaces masked_box_cell_faces(const VoxelMask& m, int n_gauss) {
    const Index n_nodes = validate(m);
    const Geometry geo(m.grid, n_gauss);
    const int D = geo.D;
    require_memory("node numbers of a voxel grid of " + std::to_string(geo.voxels()) + " voxels",
                   8.0 * static_cast<double>(geo.voxels()));
    const std::vector<std::int64_t> node = voxel_node_numbers(m);
    auto lower_is_node = [&](Index v, const Coord& c, int k) { return c[k] > 0 && node[v - geo.stride[k]] >= 0; };
    // Count the faces first (memory estimate and exact reservations): every node has its
    // +k face; a -k face only on the mask's (or the image's) boundary.
    Index faces = 0;
    for (Index v = 0; v < geo.voxels(); ++v) {
        if (node[v] < 0) continue;
        const Coord c = geo.coords(v);
        for (int k = 0; k < D; ++k) faces += 1 + (lower_is_node(v, c, k) ? 0 : 1);
    }
    const double points = static_cast<double>(faces) * geo.per_face();
    require_memory("masked box cells (" + std::to_string(faces) + " faces)", points * 8.0 * (2.0 * D + 3.0));
    CellFaces f;
    f.dim = D;
    f.n_cells = n_nodes;
    f.volumes.resize(n_nodes);
    const auto q = static_cast<std::size_t>(points);
    f.points.reserve(q * D);
    f.normals.reserve(q * D);
    f.weights.reserve(q);
    f.owner.reserve(q);
    f.neighbour.reserve(q);
    for (Index v = 0; v < geo.voxels(); ++v)
        if (node[v] >= 0) f.volumes[node[v]] = geo.volume(geo.coords(v));
    for (int k = 0; k < D; ++k) {
        for (Index v = 0; v < geo.voxels(); ++v) {
            const std::int64_t I = node[v];
            if (I < 0) continue;
            const Coord c = geo.coords(v);
            std::int64_t nb = -1;
            auto emit = [&](const double* x, const double* nrm, double w) {
                f.points.insert(f.points.end(), x, x + D);
                f.normals.insert(f.normals.end(), nrm, nrm + D);
                f.weights.push_back(w);
                f.owner.push_back(I);
                f.neighbour.push_back(nb);
            };
            if (!lower_is_node(v, c, k)) geo.face(c, k, false, emit);  // boundary face on the -k side
            nb = c[k] < geo.n[k] - 1 ? node[v + geo.stride[k]] : -1;    // -1: boundary face on the +k side
            geo.face(c, k, true, emit);
        }
    }
    return f;
}

namespace {

/// The pattern machinery of one voxel model: node numbers, window, keys.
struct Patterns {
    const Geometry& geo;
    const std::vector<std::int64_t>& node;
    std::vector<Index> voxel_of;  ///< node -> voxel
    std::vector<std::array<std::int32_t, 3>> coord_of;  ///< node -> voxel coordinates (no divisions in the row loops)
    Coord w{{0, 0, 0}};           ///< window half-widths (voxels)
    int words = 1;                ///< key words per node
    bool flags = false;           ///< clipping flags in the key (cells), not for points
    std::vector<std::uint64_t> keys;
    std::vector<Index> pattern_of, reps;

    Patterns(const Geometry& g, const std::vector<std::int64_t>& nd, Index n_nodes) : geo(g), node(nd) {
        voxel_of.resize(n_nodes);
        coord_of.resize(n_nodes);
        for (Index v = 0; v < g.voxels(); ++v)
            if (nd[v] >= 0) {
                voxel_of[nd[v]] = v;
                const Coord c = g.coords(v);
                coord_of[nd[v]] = {static_cast<std::int32_t>(c[0]), static_cast<std::int32_t>(c[1]),
                                   static_cast<std::int32_t>(c[2])};
            }
    }

    /// Node I lies within the window around voxel coordinates b.
    bool in_window(Index I, const Coord& b) const {
        for (int i = 0; i < geo.D; ++i)
            if (std::abs(static_cast<Index>(coord_of[I][i]) - b[i]) > w[i]) return false;
        return true;
    }

    void build(int threads) {
        Index cells = 1;
        for (int i = 0; i < geo.D; ++i) cells *= 2 * w[i] + 1;
        words = static_cast<int>((cells + (flags ? 2 * geo.D : 0) + 63) / 64);
        const Index n = static_cast<Index>(voxel_of.size());
        require_memory("neighbourhood-pattern keys of " + std::to_string(n) + " nodes", 8.0 * words * n + 24.0 * n);
        keys.assign(static_cast<std::size_t>(n) * words, 0);
        parallel_blocks(n, block_count(n, threads, 4096), [&](int, Index r0, Index r1) {
            for (Index I = r0; I < r1; ++I) {
                if ((I - r0) % 4096 == 0) check_interrupt("neighbourhood patterns");
                std::uint64_t* key = &keys[static_cast<std::size_t>(I) * words];
                const Coord c = geo.coords(voxel_of[I]);
                Index bit = 0;
                for (Index o0 = -w[0]; o0 <= w[0]; ++o0)
                    for (Index o1 = -w[1]; o1 <= w[1]; ++o1)
                        for (Index o2 = -w[2]; o2 <= w[2]; ++o2, ++bit) {
                            const Coord t{{c[0] + o0, c[1] + o1, c[2] + o2}};
                            bool inside = true;
                            for (int i = 0; i < 3; ++i) inside = inside && t[i] >= 0 && t[i] < geo.n[i];
                            if (inside && node[t[0] * geo.stride[0] + t[1] * geo.stride[1] + t[2] * geo.stride[2]] >= 0)
                                key[bit / 64] |= std::uint64_t{1} << (bit % 64);
                        }
                if (flags)
                    for (int i = 0; i < geo.D; ++i, bit += 2) {
                        if (c[i] == 0) key[bit / 64] |= std::uint64_t{1} << (bit % 64);
                        if (c[i] == geo.n[i] - 1) key[(bit + 1) / 64] |= std::uint64_t{1} << ((bit + 1) % 64);
                    }
            }
        });
        // Group equal keys: a hash map from a representative node to its pattern number.
        auto word = [&](Index I) { return &keys[static_cast<std::size_t>(I) * words]; };
        auto hash = [&](Index I) {
            std::uint64_t h = 1469598103934665603ull;
            for (int k = 0; k < words; ++k) h = (h ^ word(I)[k]) * 1099511628211ull + (h >> 29);
            return static_cast<std::size_t>(h);
        };
        auto equal = [&](Index a, Index b) { return std::equal(word(a), word(a) + words, word(b)); };
        std::unordered_map<Index, Index, decltype(hash), decltype(equal)> seen(1024, hash, equal);
        pattern_of.resize(n);
        for (Index I = 0; I < n; ++I) {
            auto it = seen.emplace(I, static_cast<Index>(reps.size()));
            if (it.second) reps.push_back(I);
            pattern_of[I] = it.first->second;
        }
    }

    /// Copy each pattern's row (CSR over patterns, indices = voxel offsets) to its nodes.
    /// The row lengths are known, so the result is written in place (no per-thread
    /// buffers), one value array per component (PatternRows).
    void expand(const CsrRows& rows, Index n_cols, int threads, const char* what, PatternRows& out) const {
        const Index n = static_cast<Index>(voxel_of.size());
        const int W = rows.width;
        CsrPlanes& o = out.csr;
        o.n_rows = n;
        o.n_cols = n_cols;
        o.indptr.assign(n + 1, 0);
        for (Index L = 0; L < n; ++L)
            o.indptr[L + 1] = o.indptr[L] + (rows.indptr[pattern_of[L] + 1] - rows.indptr[pattern_of[L]]);
        const auto nnz = static_cast<std::size_t>(o.indptr[n]);
        require_memory(std::string(what) + ": " + std::to_string(nnz) + " entries",
                       static_cast<double>(nnz) * (4.0 + 8.0 * W));
        o.indices.resize(nnz);
        o.planes.resize(W);
        for (auto& plane : o.planes) plane.resize(nnz);
        std::atomic<bool> missing{false};
        parallel_blocks(n, block_count(n, threads, 4096), [&](int, Index r0, Index r1) {
            for (Index L = r0; L < r1; ++L) {
                if ((L - r0) % 4096 == 0) check_interrupt(what);
                const Index p = pattern_of[L], v = voxel_of[L];
                auto to = o.indptr[L];
                for (auto e = rows.indptr[p]; e < rows.indptr[p + 1]; ++e, ++to) {
                    const std::int64_t J = node[v + rows.indices[e]];
                    if (J < 0) missing = true;  // cannot happen: equal keys, equal occupied offsets
                    o.indices[to] = static_cast<std::int32_t>(J);  // < 2^31: NodeGrid caps the node count
                    for (int c = 0; c < W; ++c) o.planes[c][to] = rows.values[static_cast<std::size_t>(e) * W + c];
                }
            }
        });
        if (missing) throw std::logic_error("voxel patterns: a pattern's node is missing");
    }
};

/// Check that rk holds the mask's nodes with one support size per direction;
/// returns the support sizes.
std::array<double, 3> uniform_support(const ReproducingKernel& rk, const VoxelMask& m, const Patterns& P) {
    const int D = m.grid.dim;
    if (rk.dim() != D)
        throw InputError("voxel patterns: the nodes are " + std::to_string(rk.dim()) + "D but the mask is " +
                         std::to_string(D) + "D");
    const Index n = static_cast<Index>(P.voxel_of.size());
    if (rk.n_nodes() != n)
        throw InputError("voxel patterns: the RK approximation has " + std::to_string(rk.n_nodes()) +
                         " nodes but the mask has " + std::to_string(n));
    const bool box = rk.parameters().support == SupportShape::Box;
    const double* sup = rk.support().data();
    std::array<double, 3> a{{0, 0, 0}};
    for (int i = 0; i < D; ++i) a[i] = sup[box ? i : 0];
    for (Index I = 0; I < n; ++I) {
        const Coord c = P.geo.coords(P.voxel_of[I]);
        for (int i = 0; i < D; ++i) {
            if (sup[I * D + (box ? i : 0)] != a[i])
                throw InputError("voxel patterns need one support size per direction for every node; node " +
                                 std::to_string(I) + " differs from node 0");
            const double x = rk.nodes()[I * D + i];
            if (!(std::abs(x - P.geo.centre(i, c[i])) <= 1e-9 * m.grid.spacing[i]))
                throw InputError("voxel patterns: node " + std::to_string(I) + " is not at the centre of voxel " +
                                 std::to_string(P.voxel_of[I]) + " of the mask (nodes must be the mask's voxels "
                                 "in C order)");
        }
    }
    return a;
}

/// The largest voxel offset w with w s < reach (reach/s rounded down, an exact
/// multiple excluded): nodes at exactly the support distance have Phi = 0 and at
/// most round-off weight (~1e-47), which the pattern rows leave out.
Index window(double reach, double s) { return std::max<Index>(0, static_cast<Index>(std::ceil(reach / s - 1e-9)) - 1); }

}  // namespace

namespace {

/// The pattern groups of a voxel model: nodes within `extra` x spacing beyond the
/// supports are in the window; flags: the key holds the clipping flags (cells).
struct Grouped {
    Index n;
    Geometry geo;
    std::vector<std::int64_t> node;
    Patterns P;

    Grouped(const ReproducingKernel& rk, const VoxelMask& m, int n_gauss, double extra, bool flags, int threads)
        : n(validate(m)), geo(m.grid, n_gauss), node(numbers(m, geo, n)), P(geo, node, n) {
        const std::array<double, 3> a = uniform_support(rk, m, P);
        for (int i = 0; i < geo.D; ++i) P.w[i] = window(a[i] + extra * m.grid.spacing[i], m.grid.spacing[i]);
        P.flags = flags;
        P.build(threads);
    }

    static std::vector<std::int64_t> numbers(const VoxelMask& m, const Geometry& geo, Index n) {
        require_memory("node numbers of a voxel grid of " + std::to_string(geo.voxels()) + " voxels",
                       8.0 * static_cast<double>(geo.voxels()) + 20.0 * n);  // + voxel_of, coord_of
        return voxel_node_numbers(m);
    }
};

}  // namespace

namespace {

/// Each pattern's row by the worker make_row(evaluator) returns (one per thread; it
/// pushes the row's entries with the voxel offsets as indices), copied to the nodes.
template <class MakeRow>
PatternRows pattern_rows(const ReproducingKernel& rk, const Grouped& G, int width, int threads, const char* what,
                         MakeRow&& make_row) {
    PatternRows out;
    out.n_patterns = static_cast<Index>(G.P.reps.size());
    CsrRows rows;
    detail::dispatch(rk, [&](auto tag) {
        using E = typename decltype(tag)::type;
        rows = build_csr_rows(out.n_patterns, G.n, width, threads, [&] { return make_row(E(rk)); }, what);
    });
    G.P.expand(rows, G.n, threads, what, out);
    return out;
}

}  // namespace

PatternRows voxel_smoothed_gradients(const ReproducingKernel& rk, const VoxelMask& m, int n_gauss, int threads) {
    const Grouped G(rk, m, n_gauss, 0.5, true, threads);
    const Geometry& geo = G.geo;
    const Patterns& P = G.P;
    const int D = geo.D;
    // One representative cell per row: Psi at every Gauss point of its 2 dim faces
    // (interior faces included), accumulated as (1/V) w Psi n with n outward.
    return pattern_rows(rk, G, D, threads, "SCNI smoothed gradients (patterns)", [&](auto evaluator) {
        return [&, ev = std::move(evaluator), slot = std::vector<std::int32_t>(G.n, -1), touched = std::vector<Index>(),
                sorted = std::vector<Index>(), acc = std::vector<double>()](Index p, RowSink& sink) mutable {
            const Index L = P.reps[p];
            const Coord c = geo.coords(P.voxel_of[L]);
            touched.clear();
            acc.clear();
            const double inv_v = 1.0 / geo.volume(c);
            auto add = [&](const double* x, const double* nrm, double w) {
                ev.template eval<false, false>(x, L, "face point of cell");
                const double s = w * inv_v;
                for (std::size_t j = 0; j < ev.ids().size(); ++j) {
                    const Index I = ev.ids()[j];
                    if (!P.in_window(I, c)) continue;  // round-off weight only
                    if (slot[I] < 0) {
                        slot[I] = static_cast<std::int32_t>(touched.size());
                        touched.push_back(I);
                        acc.resize(acc.size() + D, 0.0);
                    }
                    const double cq = s * ev.psi()[j];
                    double* ai = &acc[static_cast<std::size_t>(slot[I]) * D];
                    for (int i = 0; i < D; ++i) ai[i] += cq * nrm[i];
                }
            };
            for (int k = 0; k < D; ++k) {
                geo.face(c, k, false, add);
                geo.face(c, k, true, add);
            }
            sorted.assign(touched.begin(), touched.end());
            std::sort(sorted.begin(), sorted.end());
            for (Index I : sorted) sink.push(P.voxel_of[I] - P.voxel_of[L], &acc[static_cast<std::size_t>(slot[I]) * D]);
            for (Index I : touched) slot[I] = -1;
        };
    });
}

PatternRows voxel_node_shape_functions(const ReproducingKernel& rk, const VoxelMask& m, int threads) {
    const Grouped G(rk, m, 1, 0.0, false, threads);
    const Geometry& geo = G.geo;
    const Patterns& P = G.P;
    const int D = geo.D;
    return pattern_rows(rk, G, 1 + D, threads, "shape functions at the nodes (patterns)", [&](auto evaluator) {
        return [&, ev = std::move(evaluator)](Index p, RowSink& sink) mutable {
            const Index L = P.reps[p];
            const Coord c = geo.coords(P.voxel_of[L]);
            ev.template eval<true>(&rk.nodes()[L * D], L, "node");
            double v[4];
            for (std::size_t j = 0; j < ev.ids().size(); ++j) {
                const Index I = ev.ids()[j];
                if (!P.in_window(I, c)) continue;  // round-off weight only
                v[0] = ev.psi()[j];
                for (int k = 0; k < D; ++k) v[1 + k] = ev.dpsi()[j * D + k];
                sink.push(P.voxel_of[I] - P.voxel_of[L], v);
            }
        };
    });
}

}  // namespace myoscale::meshfree
