// Uniform bin grids for bounded-support neighbour queries; see neighbors.hpp.
#include "myoscale/meshfree/neighbors.hpp"

#include <algorithm>
#include <limits>
#include <utility>

#include "myoscale/core/errors.hpp"

namespace myoscale::meshfree {

NodeGrid::NodeGrid(const double* nodes, Index n, int dim, const double* reach, bool radial) : dim_(dim) {
    if (n > std::numeric_limits<std::int32_t>::max())
        throw InputError("meshfree: more than 2^31 - 1 nodes are not supported");
    // Support classes: class c holds nodes whose largest normalised reach
    // max_i a_Ii / amax_i lies in (1.5^-(c+1), 1.5^-c]; at most 8 classes.
    std::array<double, 3> amax{{0.0, 0.0, 0.0}};
    for (Index k = 0; k < n; ++k)
        for (int i = 0; i < dim; ++i) amax[i] = std::max(amax[i], reach[k * dim + i]);
    // Radial reaches are equal in every direction: one is kept (a query streams 1/3 less in 3D).
    stride_ = dim + (radial ? 1 : dim);
    ids_.reserve(n);
    data_.reserve(static_cast<std::size_t>(n) * stride_);
    constexpr int kClasses = 8;
    std::vector<std::vector<Index>> members(kClasses);
    for (Index k = 0; k < n; ++k) {
        double key = 0.0;
        for (int i = 0; i < dim; ++i) key = std::max(key, reach[k * dim + i] / amax[i]);
        const int c = std::min(kClasses - 1, static_cast<int>(std::floor(-std::log(key) / std::log(1.5))));
        members[std::max(0, c)].push_back(k);
    }
    for (const auto& m : members) {
        if (m.empty()) continue;
        std::array<double, 3> r{{0.0, 0.0, 0.0}};
        for (Index k : m)
            for (int i = 0; i < dim; ++i) r[i] = std::max(r[i], reach[k * dim + i]);
        levels_.push_back(build_level(nodes, reach, m, dim, r, radial));
    }
}

NodeGrid::Level NodeGrid::build_level(const double* nodes, const double* node_reach,
                                      const std::vector<Index>& members, int dim,
                                      const std::array<double, 3>& reach, bool radial) {
    Level g;
    g.reach = reach;
    g.radial = radial && dim > 1;
    const Index n = static_cast<Index>(members.size());
    std::array<double, 3> lo{}, hi{};
    for (int i = 0; i < dim; ++i) {
        lo[i] = std::numeric_limits<double>::infinity();
        hi[i] = -lo[i];
    }
    for (Index k : members)
        for (int i = 0; i < dim; ++i) {
            lo[i] = std::min(lo[i], nodes[k * dim + i]);
            hi[i] = std::max(hi[i], nodes[k * dim + i]);
        }
    // Bin width 2/3 of the reach: a query then spans about four bins per
    // direction and visits about (2 reach + h)^d / h^d candidates; the bin
    // count is capped at ~4 n so the grid never outweighs the nodes.
    // (Radial queries skip the bins outside the ball; finer bins would skip more, but
    // measured on 10^5 random nodes h = reach/2 or reach/3 were no faster.)
    double scale = 2.0 / 3.0;
    for (int attempt = 0; attempt < 64; ++attempt) {
        double total = 1.0;
        for (int i = 0; i < dim; ++i) {
            g.h[i] = std::max(reach[i] * scale, 1e-300);
            g.nb[i] = std::max<Index>(1, static_cast<Index>(std::floor((hi[i] - lo[i]) / g.h[i])) + 1);
            total *= static_cast<double>(g.nb[i]);
        }
        if (total <= 4.0 * static_cast<double>(n) + 64.0) break;
        scale *= 1.5;
    }
    for (int i = 0; i < dim; ++i) {
        g.origin[i] = lo[i];
        g.inv_h[i] = 1.0 / g.h[i];
    }
    const Index nbins = g.nb[0] * g.nb[1] * g.nb[2];
    g.start.assign(nbins + 1, 0);
    std::vector<Index> bin(n);
    for (Index m = 0; m < n; ++m) {
        const Index k = members[m];
        Index c[3] = {0, 0, 0};
        for (int i = 0; i < dim; ++i)
            c[i] = std::min<Index>(g.nb[i] - 1, static_cast<Index>((nodes[k * dim + i] - g.origin[i]) / g.h[i]));
        bin[m] = (c[0] * g.nb[1] + c[1]) * g.nb[2] + c[2];
        ++g.start[bin[m] + 1];
    }
    // Offsets into the grid-wide arrays: this level's entries follow the previous levels'.
    const auto first = static_cast<std::int64_t>(ids_.size());
    g.start[0] = first;
    for (Index b = 0; b < nbins; ++b) g.start[b + 1] += g.start[b];
    ids_.resize(first + n);
    std::vector<std::int64_t> fill(g.start.begin(), g.start.end() - 1);
    const int n_reach = stride_ - dim, stride = stride_;
    data_.resize(static_cast<std::size_t>(first + n) * stride);
    for (Index m = 0; m < n; ++m) {
        const std::int64_t k = fill[bin[m]]++;
        const Index I = members[m];
        ids_[k] = static_cast<std::int32_t>(I);
        for (int i = 0; i < dim; ++i) data_[k * stride + i] = nodes[I * dim + i];
        for (int i = 0; i < n_reach; ++i) data_[k * stride + dim + i] = node_reach[I * dim + i];
    }
    return g;
}

std::vector<Index> NodeGrid::morton_order(const double* x, Index n, int dim) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (Index I = 0; I < n; ++I)
        for (int i = 0; i < dim; ++i) {
            lo[i] = std::min(lo[i], x[I * dim + i]);
            hi[i] = std::max(hi[i], x[I * dim + i]);
        }
    std::vector<std::pair<std::uint64_t, Index>> key(n);
    for (Index I = 0; I < n; ++I) {
        std::uint64_t k = 0;
        std::uint32_t c[3] = {0, 0, 0};
        for (int i = 0; i < dim; ++i) {
            const double t = hi[i] > lo[i] ? (x[I * dim + i] - lo[i]) / (hi[i] - lo[i]) : 0.0;
            c[i] = static_cast<std::uint32_t>(std::min(1023.0, std::max(0.0, t * 1024.0)));
        }
        for (int b = 9; b >= 0; --b)
            for (int i = 0; i < dim; ++i) k = (k << 1) | ((c[i] >> b) & 1u);
        key[I] = {k, I};
    }
    std::sort(key.begin(), key.end());
    std::vector<Index> order(n);
    for (Index r = 0; r < n; ++r) order[r] = key[r].second;
    return order;
}

}  // namespace myoscale::meshfree
