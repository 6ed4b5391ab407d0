// Follower pressure load and its consistent tangent (issue 5, SPEC.md §8); see pressure.hpp.
#include "myoscale/mechanics/pressure.hpp"

#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"

namespace myoscale::mechanics {

void validate(const PressureLoad& L, Index n_nodes) {
    const Index n = L.n_points();
    if (L.shape.width != 4) throw InputError("pressure points: shape functions must carry Psi and its 3 gradients");
    if (L.shape.n_cols != n_nodes) throw InputError("pressure points: shape functions must have one column per node");
    if (static_cast<Index>(L.shape.indptr.size()) != n + 1) throw InputError("pressure points: bad indptr");
    if (static_cast<Index>(L.normals.size()) != 3 * n) throw InputError("pressure normals must have shape (n, 3)");
    if (static_cast<Index>(L.weights.size()) != n) throw InputError("pressure weights must have one entry per point");
    if (static_cast<Index>(L.pressure.size()) != n) throw InputError("pressure values must have one entry per point");
    for (Index q = 0; q < n; ++q) {
        if (!(L.weights[q] >= 0.0) || !std::isfinite(L.weights[q]))
            throw InputError("pressure point " + std::to_string(q) + " has a negative or non-finite area weight");
        if (!std::isfinite(L.pressure[q]))
            throw InputError("pressure point " + std::to_string(q) + " has a non-finite pressure");
        const double* N = &L.normals[3 * q];
        const double len = std::sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
        if (!(std::fabs(len - 1.0) <= 1e-8))
            throw InputError("pressure point " + std::to_string(q) + " has a normal of length " +
                             std::to_string(len) + " (must be a unit vector)");
    }
    for (double v : L.shape.values)
        if (!std::isfinite(v)) throw InputError("pressure points: shape functions contain non-finite values");
    for (auto c : L.shape.indices)
        if (c < 0 || c >= n_nodes) throw InputError("pressure points: column index out of range");
}

Mat3 cofactor(const Mat3& F) {
    Mat3 c;
    for (int i = 0; i < 3; ++i)
        for (int J = 0; J < 3; ++J) {
            const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, J1 = (J + 1) % 3, J2 = (J + 2) % 3;
            c(i, J) = F(i1, J1) * F(i2, J2) - F(i1, J2) * F(i2, J1);
        }
    return c;
}

namespace {
Mat3 point_F(const meshfree::CsrRows& s, const VectorXd& u, Index q) {
    Mat3 F = Mat3::Identity();
    for (auto p = s.indptr[q]; p < s.indptr[q + 1]; ++p) {
        const Index I = s.indices[p];
        const double* g = &s.values[4 * p + 1];
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) F(i, J) += u[3 * I + i] * g[J];
    }
    return F;
}

/// Levi-Civita symbol eps_abc.
inline double eps(int a, int b, int c) {
    return 0.5 * static_cast<double>((a - b) * (b - c) * (c - a));
}
}  // namespace

std::vector<double> pressure_point_deformation_gradients(const PressureLoad& L, const VectorXd& u) {
    std::vector<double> out(9 * L.n_points());
    for (Index q = 0; q < L.n_points(); ++q) {
        const Mat3 F = point_F(L.shape, u, q);
        for (int i = 0; i < 3; ++i)
            for (int J = 0; J < 3; ++J) out[9 * q + 3 * i + J] = F(i, J);
    }
    return out;
}

void add_pressure(const PressureLoad& L, const VectorXd& u, double t, VectorXd& R, VectorXd* f_ext,
                  const TangentPattern* pattern, SparseMatrixCSC* K) {
    const auto& s = L.shape;
    double* val = K ? K->valuePtr() : nullptr;
    std::vector<Index> pos;
    for (Index q = 0; q < L.n_points(); ++q) {
        const double pw = t * L.pressure[q] * L.weights[q];
        if (pw == 0.0) continue;
        const Mat3 F = point_F(s, u, q);
        const Vec3 N(L.normals[3 * q], L.normals[3 * q + 1], L.normals[3 * q + 2]);
        const Vec3 a = pw * (cofactor(F) * N);  // -(force on the body) = p cof(F) N dA0
        const auto p0 = s.indptr[q], p1 = s.indptr[q + 1];
        for (auto p = p0; p < p1; ++p) {
            const Index I = s.indices[p];
            const double psi = s.values[4 * p];
            for (int i = 0; i < 3; ++i) {
                R[3 * I + i] += psi * a[i];
                if (f_ext) (*f_ext)[3 * I + i] -= psi * a[i];
            }
        }
        if (!K) continue;
        // D_ikL = pw * d(cof(F) N)_i / dF_kL = pw * eps_ikl eps_JLM N_J F_lM = pw * eps_ikl (F_l x N)_L,
        // with F_l the l-th row of F: (F_l x N)_L = eps_LMJ F_lM N_J = eps_JLM N_J F_lM.
        Mat3 rowxN;  // rowxN(l, L) = (F_l x N)_L
        for (int l = 0; l < 3; ++l) rowxN.row(l) = Vec3(F.row(l).transpose()).cross(N).transpose();
        double D[3][3][3];
        for (int i = 0; i < 3; ++i)
            for (int k = 0; k < 3; ++k)
                for (int Lc = 0; Lc < 3; ++Lc) {
                    double v = 0.0;
                    for (int l = 0; l < 3; ++l) v += eps(i, k, l) * rowxN(l, Lc);
                    D[i][k][Lc] = pw * v;
                }
        const Index nl = p1 - p0;
        pos.resize(nl);
        for (Index c = 0; c < nl; ++c) {  // column node Kn
            const Index Kn = s.indices[p0 + c];
            const double* gK = &s.values[4 * (p0 + c) + 1];
            double DK[3][3];  // DK[i][k] = D_ikL dPsi_K/dX_L
            for (int i = 0; i < 3; ++i)
                for (int k = 0; k < 3; ++k) DK[i][k] = D[i][k][0] * gK[0] + D[i][k][1] * gK[1] + D[i][k][2] * gK[2];
            for (Index a2 = 0; a2 < nl; ++a2) pos[a2] = pattern->neighbour_position(Kn, s.indices[p0 + a2]);
            const Index self = pattern->neighbour_position(Kn, Kn);
            for (int k = 0; k < 3; ++k) {
                const Index base = pattern->offset(Kn, 0, Kn, k) - 3 * self;
                for (Index r = 0; r < nl; ++r) {
                    if (pos[r] < 0) throw PatternError("pressure tangent entry outside the assembled sparsity pattern");
                    const double psi = s.values[4 * (p0 + r)];
                    double* out = val + base + 3 * pos[r];
                    for (int i = 0; i < 3; ++i) out[i] += psi * DK[i][k];
                }
            }
        }
    }
}

}  // namespace myoscale::mechanics
