// SCNI box cells and smoothed gradients; see scni.hpp (SPEC.md §7.3).
#include "myoscale/meshfree/scni.hpp"

#include "myoscale/core/interrupt.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/meshfree/rk_evaluator.hpp"
#include "myoscale/meshfree/voxel.hpp"

namespace myoscale::meshfree {

void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
    switch (n) {
        case 1: x = {0.0}; w = {2.0}; break;
        case 2: { const double a = 1.0 / std::sqrt(3.0); x = {-a, a}; w = {1.0, 1.0}; break; }
        case 3: { const double a = std::sqrt(0.6); x = {-a, 0.0, a}; w = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0}; break; }
        case 4: {
            const double a = std::sqrt(3.0 / 7.0 - 2.0 / 7.0 * std::sqrt(1.2)), b = std::sqrt(3.0 / 7.0 + 2.0 / 7.0 * std::sqrt(1.2));
            const double wa = (18.0 + std::sqrt(30.0)) / 36.0, wb = (18.0 - std::sqrt(30.0)) / 36.0;
            x = {-b, -a, a, b}; w = {wb, wa, wa, wb}; break;
        }
        case 5: {
            const double a = std::sqrt(5.0 - 2.0 * std::sqrt(10.0 / 7.0)) / 3.0, b = std::sqrt(5.0 + 2.0 * std::sqrt(10.0 / 7.0)) / 3.0;
            const double wa = (322.0 + 13.0 * std::sqrt(70.0)) / 900.0, wb = (322.0 - 13.0 * std::sqrt(70.0)) / 900.0;
            x = {-b, -a, 0.0, a, b}; w = {wb, wa, 128.0 / 225.0, wa, wb}; break;
        }
        default: throw InputError("n_gauss must be 1..5, got " + std::to_string(n));
    }
}

CellFaces box_cell_faces(const BoxGrid& g, int n_gauss) {
    // The full mask: the masked cells (voxel.cpp) are these boxes, same faces, same order.
    VoxelMask m;
    m.grid = g;
    double voxels = 1.0;
    if (g.dim >= 1 && g.dim <= 3)
        for (int i = 0; i < g.dim; ++i) voxels *= static_cast<double>(std::max<Index>(g.shape[i], 0));
    require_memory("box cells of a grid of " + format_number(voxels) + " nodes", voxels);
    for (int i = g.dim; i < 3 && g.dim >= 1; ++i) m.grid.shape[i] = 1;
    m.mask.assign(static_cast<std::size_t>(voxels), 1);
    return masked_box_cell_faces(m, n_gauss);
}

void validate(const CellFaces& f, Index n_nodes) {
    const Index q = static_cast<Index>(f.weights.size());
    if (static_cast<Index>(f.points.size()) != q * f.dim || static_cast<Index>(f.normals.size()) != q * f.dim ||
        static_cast<Index>(f.owner.size()) != q || static_cast<Index>(f.neighbour.size()) != q)
        throw InputError("cell faces: points, normals, weights, owner and neighbour must have one row per face point");
    // One cell per node is the classic SCNI; more cells than nodes is sub-cell SCNI (each
    // node's cell split into smoothing sub-cells, see scni.hpp).
    if (f.n_cells < n_nodes)
        throw InputError("cell faces: SCNI needs at least one integration cell per node: " +
                         std::to_string(f.n_cells) + " cells for " + std::to_string(n_nodes) + " nodes");
    if (static_cast<Index>(f.volumes.size()) != f.n_cells)
        throw InputError("cell faces: volumes must have one entry per cell");
    for (Index L = 0; L < f.n_cells; ++L)
        if (!(std::isfinite(f.volumes[L]) && f.volumes[L] > 0.0))
            throw InputError("cell faces: the integration cell of node " + std::to_string(L) +
                             " has volume " + format_number(f.volumes[L]) + " (must be > 0)");
    for (Index k = 0; k < q; ++k) {
        if (f.owner[k] < 0 || f.owner[k] >= f.n_cells || f.neighbour[k] < -1 || f.neighbour[k] >= f.n_cells ||
            f.neighbour[k] == f.owner[k])
            throw InputError("cell faces: face point " + std::to_string(k) + " has owner " +
                             std::to_string(f.owner[k]) + " and neighbour " + std::to_string(f.neighbour[k]) +
                             " (owner in [0, n_cells), neighbour in [-1, n_cells), different)");
        if (!std::isfinite(f.weights[k]))
            throw InputError("cell faces: face point " + std::to_string(k) + " has a non-finite weight");
        for (int i = 0; i < f.dim; ++i)
            if (!std::isfinite(f.points[k * f.dim + i]) || !std::isfinite(f.normals[k * f.dim + i]))
                throw InputError("cell faces: face point " + std::to_string(k) + " has a non-finite coordinate or normal");
    }
}

CsrRows smoothed_gradients(const ReproducingKernel& rk, const CellFaces& f, int threads) {
    if (f.dim != rk.dim())
        throw InputError("cell faces are " + std::to_string(f.dim) + "D but the nodes are " + std::to_string(rk.dim()) + "D");
    validate(f, rk.n_nodes());
    // Cell -> (face point, sign) lists: +1 as owner, -1 as neighbour.
    const Index Q = static_cast<Index>(f.weights.size());
    std::vector<std::int64_t> start(f.n_cells + 1, 0);
    for (Index k = 0; k < Q; ++k) {
        ++start[f.owner[k] + 1];
        if (f.neighbour[k] >= 0) ++start[f.neighbour[k] + 1];
    }
    for (Index L = 0; L < f.n_cells; ++L) start[L + 1] += start[L];
    std::vector<std::int64_t> entry(start.back()), fill(start.begin(), start.end() - 1);
    for (Index k = 0; k < Q; ++k) {
        entry[fill[f.owner[k]]++] = k;                          // non-negative: owner
        if (f.neighbour[k] >= 0) entry[fill[f.neighbour[k]]++] = -k - 1;  // negative: neighbour
    }
    // Morton order of the nodes (one cell per node), or of a point of each cell (the mean
    // of its face points) when the cells are sub-cells.
    std::vector<double> where;
    if (f.n_cells != rk.n_nodes()) {
        where.assign(static_cast<size_t>(f.n_cells * f.dim), 0.0);
        for (Index L = 0; L < f.n_cells; ++L) {
            for (std::int64_t e = start[L]; e < start[L + 1]; ++e) {
                const Index q = entry[e] >= 0 ? entry[e] : -entry[e] - 1;
                for (int i = 0; i < f.dim; ++i) where[L * f.dim + i] += f.points[q * f.dim + i];
            }
            const double m = static_cast<double>(std::max<std::int64_t>(start[L + 1] - start[L], 1));
            for (int i = 0; i < f.dim; ++i) where[L * f.dim + i] /= m;
        }
    }
    const std::vector<Index> order =
        NodeGrid::morton_order(where.empty() ? rk.nodes().data() : where.data(), f.n_cells, f.dim);
    CsrRows out;
    detail::dispatch(rk, [&](auto tag) {
        using E = typename decltype(tag)::type;
        constexpr int D = decltype(E::dim_tag())::value;
        // Cells are processed in Morton (Z-curve) order of their nodes, in
        // blocks of kBlock consecutive cells of that order: Psi is evaluated
        // once per face point of the block and reused by both cells of an
        // interior face when they fall in the same (compact) block, instead of
        // once per adjacent cell. Rows are put back in cell order at the end.
        constexpr Index kBlock = 2048;
        auto make = [&] {
            struct Worker {
                E ev;
                std::vector<std::int32_t> slot;   // node -> accumulator slot of the current cell
                std::vector<Index> touched, sorted;  // sorted: touched in node order (kept: no allocation per row)
                std::vector<double> acc;
                std::vector<std::int32_t> local;  // face point -> cache entry of the current block
                std::vector<Index> cached;
                std::vector<std::int64_t> cptr;
                std::vector<Index> cid;
                std::vector<double> cpsi;
                Index block = -1;
                const CellFaces* f;
                const std::vector<std::int64_t>* start;
                const std::vector<std::int64_t>* entry;
                const std::vector<Index>* order;

                void load_block(Index b) {
                    for (Index q : cached) local[q] = -1;
                    cached.clear();
                    cptr.assign(1, 0);
                    cid.clear();
                    cpsi.clear();
                    const Index r1 = std::min<Index>((b + 1) * kBlock, f->n_cells);
                    for (Index r = b * kBlock; r < r1; ++r) {
                        // a block's face points take seconds on large supports: poll here too
                        // (the exception stops this block; parallel_blocks rethrows it after the region)
                        if ((r - b * kBlock) % 16 == 0) check_interrupt("SCNI smoothed gradients");
                        const Index L = (*order)[r];
                        for (std::int64_t e = (*start)[L]; e < (*start)[L + 1]; ++e) {
                            const std::int64_t code = (*entry)[e];
                            const Index q = code >= 0 ? code : -code - 1;
                            if (local[q] >= 0) continue;
                            local[q] = static_cast<std::int32_t>(cached.size());
                            cached.push_back(q);
                            ev.template eval<false, false>(&f->points[q * D], q, "face point");
                            cid.insert(cid.end(), ev.ids().begin(), ev.ids().end());
                            cpsi.insert(cpsi.end(), ev.psi().begin(), ev.psi().end());
                            cptr.push_back(static_cast<std::int64_t>(cid.size()));
                        }
                    }
                    block = b;
                }

                void operator()(Index r, RowSink& sink) {
                    if (r / kBlock != block) load_block(r / kBlock);
                    const Index L = (*order)[r];
                    touched.clear();
                    acc.clear();
                    const double inv_v = 1.0 / f->volumes[L];
                    for (std::int64_t e = (*start)[L]; e < (*start)[L + 1]; ++e) {
                        const std::int64_t code = (*entry)[e];
                        const Index q = code >= 0 ? code : -code - 1;
                        const double s = (code >= 0 ? 1.0 : -1.0) * f->weights[q] * inv_v;
                        const double* nq = &f->normals[q * D];
                        const std::int32_t c0 = local[q];
                        for (std::int64_t j = cptr[c0]; j < cptr[c0 + 1]; ++j) {
                            const Index I = cid[j];
                            if (slot[I] < 0) {
                                slot[I] = static_cast<std::int32_t>(touched.size());
                                touched.push_back(I);
                                acc.resize(acc.size() + D, 0.0);
                            }
                            const double c = s * cpsi[j];
                            double* a = &acc[static_cast<std::size_t>(slot[I]) * D];
                            for (int i = 0; i < D; ++i) a[i] += c * nq[i];
                        }
                    }
                    sorted.assign(touched.begin(), touched.end());
                    std::sort(sorted.begin(), sorted.end());
                    for (Index I : sorted) sink.push(I, &acc[static_cast<std::size_t>(slot[I]) * D]);
                    for (Index I : touched) slot[I] = -1;
                }
            };
            Worker w{E(rk), std::vector<std::int32_t>(rk.n_nodes(), -1), {}, {}, {},
                     std::vector<std::int32_t>(f.weights.size(), -1), {}, {}, {}, {}, -1, &f, &start, &entry, &order};
            return w;
        };
        out = unpermute_rows(build_csr_rows(f.n_cells, rk.n_nodes(), D, threads, make, "SCNI smoothed gradients"), order);
    });
    return out;
}

}  // namespace myoscale::meshfree
