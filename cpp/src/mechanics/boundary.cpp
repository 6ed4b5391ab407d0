// Penalty Dirichlet conditions, reactions, rigid-mode check (SPEC.md §8); see boundary.hpp.
#include "myoscale/mechanics/boundary.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <Eigen/Eigenvalues>

#include "myoscale/core/errors.hpp"

namespace myoscale::mechanics {

void validate(const PenaltyBoundary& bc, Index n_nodes) {
    const Index n = bc.n_points();
    if (bc.psi.width != 1) throw InputError("boundary Psi must have one value per entry");
    if (bc.psi.n_cols != n_nodes) throw InputError("boundary Psi must have one column per node");
    if (static_cast<Index>(bc.psi.indptr.size()) != n + 1) throw InputError("boundary Psi: bad indptr");
    if (static_cast<Index>(bc.points.size()) != 3 * n) throw InputError("boundary points must have shape (n, 3)");
    if (static_cast<Index>(bc.areas.size()) != n) throw InputError("boundary areas must have one entry per point");
    if (static_cast<Index>(bc.mask.size()) != 3 * n) throw InputError("boundary mask must have shape (n, 3)");
    if (static_cast<Index>(bc.g.size()) != 3 * n) throw InputError("prescribed displacements must have shape (n, 3)");
    if (!(bc.beta > 0.0) || !std::isfinite(bc.beta)) throw InputError("penalty beta must be finite and > 0");
    for (Index B = 0; B < n; ++B)
        if (!(bc.areas[B] >= 0.0) || !std::isfinite(bc.areas[B]))
            throw InputError("boundary point " + std::to_string(B) + " has a negative or non-finite area");
    for (double v : bc.g)
        if (!std::isfinite(v)) throw InputError("prescribed displacements contain non-finite values");
    for (auto c : bc.psi.indices)
        if (c < 0 || c >= n_nodes) throw InputError("boundary Psi: column index out of range");
}

namespace {
Vec3 uh_at(const PenaltyBoundary& bc, const VectorXd& u, Index B) {
    Vec3 v = Vec3::Zero();
    for (auto p = bc.psi.indptr[B]; p < bc.psi.indptr[B + 1]; ++p)
        for (int i = 0; i < 3; ++i) v[i] += bc.psi.values[p] * u[3 * bc.psi.indices[p] + i];
    return v;
}
}  // namespace

void add_penalty(const PenaltyBoundary& bc, const VectorXd& u, double load, VectorXd& R, VectorXd* f_pen,
                 const TangentPattern* pattern, SparseMatrixCSC* K) {
    double* val = K ? K->valuePtr() : nullptr;
    for (Index B = 0; B < bc.n_points(); ++B) {
        const std::uint8_t* m = &bc.mask[3 * B];
        if (!(m[0] | m[1] | m[2]) || bc.areas[B] == 0.0) continue;
        const Vec3 uh = uh_at(bc, u, B);
        const double w = bc.beta * bc.areas[B];
        Vec3 f;
        for (int i = 0; i < 3; ++i) f[i] = m[i] ? w * (uh[i] - load * bc.g[3 * B + i]) : 0.0;
        const auto p0 = bc.psi.indptr[B], p1 = bc.psi.indptr[B + 1];
        for (auto p = p0; p < p1; ++p) {
            const Index I = bc.psi.indices[p];
            for (int i = 0; i < 3; ++i) {
                R[3 * I + i] += bc.psi.values[p] * f[i];
                if (f_pen) (*f_pen)[3 * I + i] += bc.psi.values[p] * f[i];
            }
        }
        if (!K) continue;
        for (auto q = p0; q < p1; ++q) {
            const Index Kn = bc.psi.indices[q];
            for (auto p = p0; p < p1; ++p) {
                const Index I = bc.psi.indices[p];
                const double k = w * bc.psi.values[p] * bc.psi.values[q];
                for (int i = 0; i < 3; ++i)
                    if (m[i]) val[pattern->offset(I, i, Kn, i)] += k;
            }
        }
    }
}

Vec3 penalty_reaction(const PenaltyBoundary& bc, const VectorXd& u, double load,
                      const std::vector<std::int64_t>& point_set) {
    Vec3 r = Vec3::Zero();
    for (auto B : point_set) {
        if (B < 0 || B >= bc.n_points()) throw InputError("reaction set: boundary point index out of range");
        const Vec3 uh = uh_at(bc, u, B);
        for (int i = 0; i < 3; ++i)
            if (bc.mask[3 * B + i]) r[i] -= bc.beta * bc.areas[B] * (uh[i] - load * bc.g[3 * B + i]);
    }
    return r;
}

}  // namespace myoscale::mechanics
