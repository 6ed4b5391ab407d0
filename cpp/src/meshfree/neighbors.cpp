// Uniform bin grid for bounded-support neighbour queries; see neighbors.hpp.
#include "myoscale/meshfree/neighbors.hpp"

#include <limits>

#include "myoscale/core/errors.hpp"

namespace myoscale::meshfree {

NodeGrid::NodeGrid(const double* nodes, Index n, int dim, const std::array<double, 3>& reach)
    : dim_(dim), reach_(reach) {
    if (n > std::numeric_limits<std::int32_t>::max())
        throw InputError("meshfree: more than 2^31 - 1 nodes are not supported");
    std::array<double, 3> lo{}, hi{};
    for (int i = 0; i < dim; ++i) {
        lo[i] = std::numeric_limits<double>::infinity();
        hi[i] = -lo[i];
    }
    for (Index k = 0; k < n; ++k)
        for (int i = 0; i < dim; ++i) {
            lo[i] = std::min(lo[i], nodes[k * dim + i]);
            hi[i] = std::max(hi[i], nodes[k * dim + i]);
        }
    // Bin width 2/3 of the reach: a query then spans about four bins per
    // direction and visits about (2 reach + h)^d / h^d candidates; the bin
    // count is capped at ~4 n so the grid never outweighs the nodes.
    double scale = 2.0 / 3.0;
    for (int attempt = 0; attempt < 64; ++attempt) {
        double total = 1.0;
        for (int i = 0; i < dim; ++i) {
            h_[i] = std::max(reach[i] * scale, 1e-300);
            nb_[i] = std::max<Index>(1, static_cast<Index>(std::floor((hi[i] - lo[i]) / h_[i])) + 1);
            total *= static_cast<double>(nb_[i]);
        }
        if (total <= 4.0 * static_cast<double>(n) + 64.0) break;
        scale *= 1.5;
    }
    for (int i = 0; i < dim; ++i) origin_[i] = lo[i];
    const Index nbins = nb_[0] * nb_[1] * nb_[2];
    start_.assign(nbins + 1, 0);
    std::vector<Index> bin(n);
    for (Index k = 0; k < n; ++k) {
        Index c[3] = {0, 0, 0};
        for (int i = 0; i < dim; ++i)
            c[i] = std::min<Index>(nb_[i] - 1, static_cast<Index>((nodes[k * dim + i] - origin_[i]) / h_[i]));
        bin[k] = (c[0] * nb_[1] + c[1]) * nb_[2] + c[2];
        ++start_[bin[k] + 1];
    }
    for (Index b = 0; b < nbins; ++b) start_[b + 1] += start_[b];
    ids_.resize(n);
    std::vector<std::int64_t> fill(start_.begin(), start_.end() - 1);
    for (Index k = 0; k < n; ++k) ids_[fill[bin[k]]++] = static_cast<std::int32_t>(k);
}

}  // namespace myoscale::meshfree
