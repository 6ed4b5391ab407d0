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

void check_rigid_body_modes(const PenaltyBoundary& bc, double rel_tol) {
    // RK reproduces linear fields, so a rigid mode's u^h(x_B) is the mode itself:
    // the penalty energy of mode combination c is c^T G c with G below.
    const Index n = bc.n_points();
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (Index B = 0; B < n; ++B)
        for (int i = 0; i < 3; ++i) {
            lo[i] = std::min(lo[i], bc.points[3 * B + i]);
            hi[i] = std::max(hi[i], bc.points[3 * B + i]);
        }
    const Vec3 c = 0.5 * (lo + hi);
    const double size = std::max(1e-300, (hi - lo).maxCoeff());
    Eigen::Matrix<double, 6, 6> G = Eigen::Matrix<double, 6, 6>::Zero();
    double total = 0.0;
    for (Index B = 0; B < n; ++B) {
        const Vec3 x = (Vec3(bc.points[3 * B], bc.points[3 * B + 1], bc.points[3 * B + 2]) - c) / size;
        Eigen::Matrix<double, 3, 6> modes;
        modes.leftCols<3>().setIdentity();
        for (int a = 0; a < 3; ++a) modes.col(3 + a) = Vec3::Unit(a).cross(x);
        for (int i = 0; i < 3; ++i)
            if (bc.mask[3 * B + i]) {
                G += bc.areas[B] * modes.row(i).transpose() * modes.row(i);
                total += bc.areas[B];
            }
    }
    const char* names[6] = {"translation in x", "translation in y", "translation in z",
                            "rotation about x", "rotation about y", "rotation about z"};
    if (total <= 0.0)
        throw SolverError("no displacement is constrained: all six rigid-body modes are free; add Dirichlet "
                          "conditions (fixed, roller or prescribed) before solving");
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(G);
    // the free subspace: eigenvectors of (numerically) zero penalty energy; a unit mode is
    // named when most of it lies in that subspace
    std::vector<int> null;
    for (int m = 0; m < 6; ++m)
        if (es.eigenvalues()[m] <= rel_tol * total) null.push_back(m);
    std::string free;
    if (!null.empty()) {
        for (int e = 0; e < 6; ++e) {
            double w = 0.0;
            for (int m : null) w += es.eigenvectors()(e, m) * es.eigenvectors()(e, m);
            if (w > 0.5) free += (free.empty() ? "" : ", ") + std::string(names[e]);
        }
        if (free.empty()) free = std::to_string(null.size()) + " combination(s) of translations and rotations";
    }
    if (!free.empty())
        throw SolverError("the boundary conditions leave rigid-body modes free (" + free +
                          "): the tangent would be singular; constrain them (e.g. a roller plane normal to "
                          "each free translation, or a second constrained plane against rotation)");
}

}  // namespace myoscale::mechanics
