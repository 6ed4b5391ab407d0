// Kinematics and tensor algebra, SPEC.md §6.1 and §0.
#include "myoscale/mechanics/kinematics.hpp"

#include <cmath>

namespace myoscale::mechanics {

Tensor4 otimes(const Mat3& X, const Mat3& Y) {
    Tensor4 T;
    T.m = flatten(X) * flatten(Y).transpose();
    return T;
}

Tensor4 odot(const Mat3& X, const Mat3& Y) {
    Tensor4 T;
    for (int I = 0; I < 3; ++I)
        for (int J = 0; J < 3; ++J)
            for (int K = 0; K < 3; ++K)
                for (int L = 0; L < 3; ++L) T(I, J, K, L) = 0.5 * (X(I, K) * Y(J, L) + X(I, L) * Y(J, K));
    return T;
}

Kinematics compute_kinematics(const Mat3& F, const Vec3& N) {
    Kinematics k;
    k.F = F;
    k.N = N;
    k.J = F.determinant();
    k.C = F.transpose() * F;
    k.Cinv = k.C.inverse();
    k.Finv_t = F * k.Cinv;  // F C⁻¹ = F F⁻¹ F⁻ᵀ = F⁻ᵀ
    k.I1 = k.C.trace();
    k.I2 = 0.5 * (k.I1 * k.I1 - k.C.squaredNorm());  // tr C² = C:C for symmetric C
    k.I4 = N.dot(k.C * N);
    const double cr = std::cbrt(k.J);  // cbrt is much cheaper than pow(J, -2/3)
    k.J23 = 1.0 / (cr * cr);
    k.J43 = k.J23 * k.J23;
    k.Ib1 = k.J23 * k.I1;
    k.Ib2 = k.J43 * k.I2;
    k.Ib4 = k.J23 * k.I4;
    return k;
}

Mat3 fibre_frame(const Vec3& f) {
    int least = 0;
    for (int a = 1; a < 3; ++a)
        if (std::abs(f(a)) < std::abs(f(least))) least = a;
    const Vec3 s = f.cross(Vec3::Unit(least)).normalized();
    Mat3 R;
    R.col(0) = f;
    R.col(1) = s;
    R.col(2) = f.cross(s);
    return R;
}

Tensor4 first_elasticity_tensor(const Mat3& F, const Tensor4& Cm, const Mat3& S) {
    Tensor4 A;
    for (int i = 0; i < 3; ++i)
        for (int J = 0; J < 3; ++J)
            for (int k = 0; k < 3; ++k)
                for (int L = 0; L < 3; ++L) {
                    double a = (i == k) ? S(J, L) : 0.0;
                    for (int P = 0; P < 3; ++P)
                        for (int Q = 0; Q < 3; ++Q) a += F(i, P) * F(k, Q) * Cm(P, J, Q, L);
                    A(i, J, k, L) = a;
                }
    return A;
}

}  // namespace myoscale::mechanics
