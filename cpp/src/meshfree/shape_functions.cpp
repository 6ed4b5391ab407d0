// RK shape functions at arbitrary points; see shape_functions.hpp (SPEC.md §7.2).
#include "myoscale/meshfree/shape_functions.hpp"

#include <sstream>

#include "myoscale/core/validate.hpp"
#include "myoscale/meshfree/rk_evaluator.hpp"

namespace myoscale::meshfree {

std::string describe_point(const char* what, Index id, const double* x, int dim) {
    std::ostringstream os;
    os.precision(10);
    os << what << " " << id << " at (";
    for (int i = 0; i < dim; ++i) os << (i ? ", " : "") << x[i];
    os << ")";
    return os.str();
}

namespace {

std::vector<double> node_reach(const double* support, Index n, int dim, SupportShape shape) {
    std::vector<double> r(n * dim);
    for (Index I = 0; I < n; ++I)
        for (int i = 0; i < dim; ++i) r[I * dim + i] = support[I * dim + (shape == SupportShape::Box ? i : 0)];
    return r;
}

const double* checked(const double* nodes, const double* support, Index n, int dim, SupportShape shape) {
    if (dim < 1 || dim > 3) throw InputError("meshfree: dim must be 1, 2 or 3, got " + std::to_string(dim));
    if (n < 1) throw InputError("meshfree: at least one node is required");
    for (Index I = 0; I < n; ++I)
        for (int i = 0; i < dim; ++i) {
            if (!std::isfinite(nodes[I * dim + i]))
                throw InputError(describe_point("node", I, nodes + I * dim, dim) + " has a non-finite coordinate");
            const double a = support[I * dim + (shape == SupportShape::Box ? i : 0)];
            if (!(std::isfinite(a) && a > 0.0))
                throw InputError("support size of node " + std::to_string(I) + " must be finite and > 0, got " +
                                 format_number(a));
        }
    return nodes;
}

}  // namespace

void validate(const RKParameters& p) {
    if (!(p.rcond_min >= 0.0 && p.rcond_min < 1.0))
        throw InputError("RKParameters.rcond_min must lie in [0, 1), got " + format_number(p.rcond_min));
}

ReproducingKernel::ReproducingKernel(const double* nodes, const double* support, Index n, int dim,
                                     const RKParameters& p)
    : dim_(dim),
      n_(n),
      p_(p),
      nodes_(checked(nodes, support, n, dim, p.support), nodes + n * dim),
      support_(support, support + n * dim),
      reach_(node_reach(support, n, dim, p.support)),
      grid_(nodes, n, dim, reach_.data(), p.support == SupportShape::Radial) {
    validate(p);
    for (int i = 0; i < dim; ++i) {
        double s = 0.0;
        for (Index I = 0; I < n; ++I) s += support_[I * dim + (p.support == SupportShape::Box ? i : 0)];
        scale_[i] = s / static_cast<double>(n);
    }
}

CsrPlanes ReproducingKernel::evaluate_planes(const double* points, Index n_points, bool gradients,
                                             int threads) const {
    for (Index q = 0; q < n_points * dim_; ++q)
        if (!std::isfinite(points[q]))
            throw InputError(describe_point("point", q / dim_, points + (q / dim_) * dim_, dim_) +
                             " has a non-finite coordinate");
    const int width = gradients ? 1 + dim_ : 1;
    // Points are evaluated in Z-curve order (each row written straight to its place in input
    // order): points in input order may jump around the domain, and each query then misses
    // the cache on the bins and node data the previous one loaded (on 10^5 scattered nodes in
    // random order the neighbour search was ~3/4 of the time, nearly all of it waiting for
    // memory). Each point's row does not depend on the order, so the result is the same.
    // Two passes (build_csr_planes_counted): the search keeps each row's grid entries, the
    // evaluation then starts from them and writes the row in its final place.
    const std::vector<Index> order = NodeGrid::morton_order(points, n_points, dim_);
    auto run = [&](const std::vector<Index>* perm) {
        CsrPlanes out;
        detail::dispatch(*this, [&](auto tag) {
            using E = typename decltype(tag)::type;
            constexpr int D = decltype(E::dim_tag())::value;
            struct Worker {
                E ev;
                const double* points;
                const std::vector<Index>* perm;
                bool gradients;
                Index point(Index r) const { return perm ? (*perm)[r] : r; }
                void count(Index r, Buffer<std::uint32_t>& keys) const { ev.collect(points + point(r) * D, keys); }
                void fill(Index r, const std::uint32_t* keys, std::size_t n, std::int32_t* indices, double* const* planes) {
                    const Index q = point(r);
                    const double* x = points + q * D;
                    if (gradients)
                        ev.template eval_entries<true>(x, keys, n, q, "point");
                    else
                        ev.template eval_entries<false>(x, keys, n, q, "point");
                    for (std::size_t j = 0; j < n; ++j) indices[j] = static_cast<std::int32_t>(ev.ids()[j]);
                    std::copy_n(ev.psi().begin(), n, planes[0]);
                    if (gradients)
                        for (int k = 0; k < D; ++k) {
                            double* g = planes[1 + k];
                            for (std::size_t j = 0; j < n; ++j) g[j] = ev.dpsi()[j * D + k];
                        }
                }
            };
            out = build_csr_planes_counted(n_points, n_, width, threads, perm,
                                           [&] { return Worker{E(*this), points, perm, gradients}; },
                                           "shape-function evaluation");
        });
        return out;
    };
    try {
        return run(&order);
    } catch (const InputError&) {
        // Report the first bad point in input order, as an evaluation in that order does.
        run(nullptr);
        throw;
    }
}

CsrRows ReproducingKernel::evaluate(const double* points, Index n_points, bool gradients, int threads) const {
    CsrPlanes p = evaluate_planes(points, n_points, gradients, threads);
    CsrRows out;
    out.n_rows = p.n_rows;
    out.n_cols = p.n_cols;
    out.width = static_cast<int>(p.planes.size());
    out.indptr.assign(p.indptr.begin(), p.indptr.end());
    out.indices.assign(p.indices.begin(), p.indices.end());
    Buffer<std::int32_t>().swap(p.indices);
    const std::size_t nnz = out.indices.size(), w = p.planes.size();
    out.values.resize(nnz * w);
    for (std::size_t c = 0; c < w; ++c) {
        for (std::size_t e = 0; e < nnz; ++e) out.values[e * w + c] = p.planes[c][e];
        Buffer<double>().swap(p.planes[c]);
    }
    return out;
}

}  // namespace myoscale::meshfree
