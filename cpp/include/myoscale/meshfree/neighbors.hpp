// Neighbour search for bounded-support queries (SPEC.md §7.2: "which nodes
// cover x"). A uniform cell grid ("bins") over the node positions: building
// it is a counting sort, O(N); a query visits the bins within the largest
// support around x, O(1) for a bounded node density, so evaluating shape
// functions at P points costs O(N + P). The same structure serves voxel grids
// and scattered nodes (whose support sizes come from a k-nearest-neighbour
// query, done once with a k-d tree in Python: scipy.spatial.cKDTree).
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
    /// nodes: n x dim row-major; reach: per-direction search half-width (the
    /// largest support size a_i over all nodes).
    NodeGrid(const double* nodes, Index n, int dim, const std::array<double, 3>& reach);

    /// Call f(node) for every node whose bin lies within `reach` of x (a
    /// superset of the nodes whose support covers x; the caller filters).
    template <class F>
    void for_each_candidate(const double* x, F&& f) const {
        Index lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
        for (int i = 0; i < dim_; ++i) {
            const double a = (x[i] - reach_[i] - origin_[i]) / h_[i];
            const double b = (x[i] + reach_[i] - origin_[i]) / h_[i];
            if (!(b >= 0.0) || !(a < static_cast<double>(nb_[i]))) return;  // also rejects NaN
            lo[i] = std::max<Index>(0, static_cast<Index>(std::floor(a)));
            hi[i] = std::min<Index>(nb_[i] - 1, static_cast<Index>(std::floor(b)));
        }
        for (Index i0 = lo[0]; i0 <= hi[0]; ++i0)
            for (Index i1 = lo[1]; i1 <= hi[1]; ++i1)
                for (Index i2 = lo[2]; i2 <= hi[2]; ++i2) {
                    const Index b = (i0 * nb_[1] + i1) * nb_[2] + i2;
                    for (std::int64_t k = start_[b]; k < start_[b + 1]; ++k) f(static_cast<Index>(ids_[k]));
                }
    }

    Index n_bins() const { return static_cast<Index>(start_.size()) - 1; }

private:
    int dim_;
    std::array<double, 3> origin_{}, h_{{1.0, 1.0, 1.0}}, reach_{};
    std::array<Index, 3> nb_{{1, 1, 1}};
    std::vector<std::int64_t> start_;
    std::vector<std::int32_t> ids_;
};

}  // namespace myoscale::meshfree
