// Neighbour search for bounded-support queries (SPEC.md §7.2: "which nodes
// cover x"). Uniform cell grids ("bins") over the node positions: building
// one is a counting sort, O(N); a query visits the bins within the largest
// support around x, O(1) for a bounded node density, so evaluating shape
// functions at P points costs O(N + P). The same structure serves voxel grids
// and scattered nodes (whose support sizes come from a k-nearest-neighbour
// query, done once with a k-d tree in Python: scipy.spatial.cKDTree).
//
// Scattered nodes have supports that vary by a factor 2-3; one grid searched
// with the largest support would visit ~(a_max / a_mean)^dim times too many
// candidates. Nodes are therefore split into classes of similar support size
// (ratio <= 1.5 within a class), each with its own bin grid and search reach.
//
// Each bin grid also keeps its nodes' coordinates and reach in bin order, so a
// query streams through contiguous memory instead of gathering coordinates by
// node index (on 10^5 scattered nodes that gather was half of the evaluation
// time: a cache miss per candidate, found with perf).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "myoscale/core/types.hpp"

namespace myoscale::meshfree {

class NodeGrid {
public:
    /// nodes: n x dim row-major; reach: n x dim, the search half-width of each
    /// node per direction (its support size a_Ii). radial: the supports are balls of
    /// radius reach(I, 0) (all columns equal); bins outside the ball are not visited.
    NodeGrid(const double* nodes, Index n, int dim, const double* reach, bool radial = false);

    /// Call f(node, x_node, reach_node) (pointers to dim coordinates and dim
    /// reaches; for radial grids one reach, the ball's radius) for every node whose bin lies within its class's reach of x (a
    /// superset of the nodes whose support covers x; the caller filters).
    template <class F>
    void for_each_candidate(const double* x, F&& f) const {
        auto each = [&](const std::int32_t* ids, const double* data, std::int64_t count, int stride) {
            for (std::int64_t k = 0; k < count; ++k) f(static_cast<Index>(ids[k]), data + k * stride, data + k * stride + dim_);
        };
        for (const Level& g : levels_) g.visit(dim_, x, ids_.data(), data_.data(), stride_, each);
    }

    /// The same candidates, in the same order, as contiguous runs: f(ids, data, count, stride)
    /// with entry k's node ids[k], coordinates data + k stride and reach data + k stride + dim
    /// (a caller can filter a run without a call per candidate).
    template <class F>
    void for_each_run(const double* x, F&& f) const {
        for (const Level& g : levels_) g.visit(dim_, x, ids_.data(), data_.data(), stride_, f);
    }

    Index n_levels() const { return static_cast<Index>(levels_.size()); }

    /// Every level's entries in one array each (node ids; stride() doubles per entry:
    /// coordinates, then the reach): the data pointer of a run is entry_data(e) of its
    /// first entry e, so a caller can keep the entries it found as 32-bit positions e
    /// (shape functions: a counting pass, then the evaluation from the kept positions);
    /// a run's first entry is its ids pointer - entry_ids().
    int stride() const { return stride_; }
    const std::int32_t* entry_ids() const { return ids_.data(); }
    const double* entry_data(std::int64_t e) const { return data_.data() + e * stride_; }

    /// Indices 0..n-1 of the n points x (n x dim) sorted along a Z-curve (10 bits per
    /// direction over their bounding box): consecutive runs are spatially compact, so
    /// queries made in this order reuse the bins (and cache lines) of the previous one.
    static std::vector<Index> morton_order(const double* x, Index n, int dim);

private:
    struct Level {
        std::array<double, 3> origin{}, h{{1.0, 1.0, 1.0}}, inv_h{{1.0, 1.0, 1.0}}, reach{};
        std::array<Index, 3> nb{{1, 1, 1}};
        std::vector<std::int64_t> start;  ///< bin b's entries: start[b] .. start[b + 1] - 1 of the grid's arrays

        bool radial = false;  ///< spherical reach: bins beyond the sphere are skipped

        template <class F>
        void visit(int dim, const double* x, const std::int32_t* ids, const double* data, int stride, F& f) const {
            // Bin ranges by multiplying with 1 / h, widened by 1e-9 + 1e-15 |t| bins (t: the
            // bin coordinate): a multiplication costs a fraction of a division (two per bin
            // column were a sixth of a query), and the margin, larger than any difference of
            // their rounding, keeps every bin the division would visit (a margin's extra bin
            // holds no covering node: the nodes found are the same, in the same order).
            auto down = [](double t) { return t - (1e-9 + 1e-15 * std::abs(t)); };
            auto up = [](double t) { return t + (1e-9 + 1e-15 * std::abs(t)); };
            Index lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
            for (int i = 0; i < dim; ++i) {
                const double a = down((x[i] - reach[i] - origin[i]) * inv_h[i]);
                const double b = up((x[i] + reach[i] - origin[i]) * inv_h[i]);
                if (!(b >= 0.0) || !(a < static_cast<double>(nb[i]))) return;  // also rejects NaN
                lo[i] = std::max<Index>(0, static_cast<Index>(std::floor(a)));
                hi[i] = std::min<Index>(nb[i] - 1, static_cast<Index>(std::floor(b)));
            }
            // The bins of one (i0, i1) column are consecutive in `start`, so a run of
            // them is one contiguous stretch of entries (same order as bin by bin).
            auto run = [&](Index i0, Index i1, Index j_lo, Index j_hi) {
                const Index b = (i0 * nb[1] + i1) * nb[2];
                const std::int64_t k0 = start[b + j_lo], k1 = start[b + j_hi + 1];
                if (k1 > k0) f(ids + k0, data + static_cast<std::size_t>(k0) * stride, k1 - k0, stride);
            };
            if (!radial || dim == 1) {
                for (Index i0 = lo[0]; i0 <= hi[0]; ++i0)
                    for (Index i1 = lo[1]; i1 <= hi[1]; ++i1) run(i0, i1, lo[2], hi[2]);
                return;
            }
            // Radial reach R: skip the bins whose box is at least R from x. gap() is the
            // distance from x_i to bin j's slab, made slightly smaller and the remaining
            // half-width slightly larger, so that round-off never drops a node within R
            // (the visit order of the bins kept is unchanged: same results bit for bit).
            const double R2 = reach[0] * reach[0];
            auto gap = [&](int i, Index j) {
                const double l = origin[i] + static_cast<double>(j) * h[i];
                const double g = std::max(0.0, std::max(l - x[i], x[i] - (l + h[i])) - 1e-9 * h[i]);
                return g * g;
            };
            auto span = [&](int i, double r2, Index& j_lo, Index& j_hi) {
                const double s = std::sqrt(r2) * (1.0 + 1e-12) + 1e-9 * h[i];
                j_lo = std::max<Index>(lo[i], static_cast<Index>(std::floor(down((x[i] - s - origin[i]) * inv_h[i]))));
                j_hi = std::min<Index>(hi[i], static_cast<Index>(std::floor(up((x[i] + s - origin[i]) * inv_h[i]))));
            };
            Index j_lo, j_hi;
            for (Index i0 = lo[0]; i0 <= hi[0]; ++i0) {
                const double r0 = R2 - gap(0, i0);
                if (!(r0 > 0.0)) continue;
                if (dim == 2) {
                    span(1, r0, j_lo, j_hi);
                    for (Index i1 = j_lo; i1 <= j_hi; ++i1) run(i0, i1, 0, 0);
                    continue;
                }
                for (Index i1 = lo[1]; i1 <= hi[1]; ++i1) {
                    const double r1 = r0 - gap(1, i1);
                    if (!(r1 > 0.0)) continue;
                    span(2, r1, j_lo, j_hi);
                    if (j_lo <= j_hi) run(i0, i1, j_lo, j_hi);
                }
            }
        }
    };

    /// Appends the level's entries (in bin order) to ids_ and data_.
    Level build_level(const double* nodes, const double* node_reach, const std::vector<Index>& members,
                      int dim, const std::array<double, 3>& reach, bool radial);

    int dim_;
    int stride_ = 0;  ///< doubles per entry of data_: 2 dim, or dim + 1 for radial reaches
    std::vector<Level> levels_;
    std::vector<std::int32_t> ids_;  ///< every level's entries, level after level, each in bin order
    std::vector<double> data_;       ///< per entry: dim coordinates, then dim reaches (radial: one)
};

}  // namespace myoscale::meshfree
