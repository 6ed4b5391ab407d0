// B-spline kernels of the reproducing-kernel approximation (SPEC.md §7.1,
// dissertation eqs 5.11-5.12) and the box / radial kernel functions built on
// them. Normalisation is irrelevant (the RK correction removes it), so the
// splines are used exactly as SPEC writes them.
#pragma once

#include <cmath>

namespace myoscale::meshfree {

enum class KernelKind { CubicBSpline, QuinticBSpline };
enum class SupportShape { Box, Radial };

/// phi(z) and dphi/dz for z = |x - x_I| / a >= 0.
struct KernelValue {
    double phi;
    double dphi;
};

/// Cubic B-spline, SPEC.md §7.1 (eq 5.11): C2, support z < 1.
/// Both pieces are computed and one is selected (no branch: z <= 1/2 holds for a random
/// fraction of the neighbours, and a branch on it was mispredicted often); the same values.
inline KernelValue cubic_bspline(double z) {
    const double t = 1.0 - z;  // 4/3 - 4z + 4z^2 - 4/3 z^3 = 4/3 (1 - z)^3
    const double inner = 2.0 / 3.0 - 4.0 * z * z + 4.0 * z * z * z, d_inner = -8.0 * z + 12.0 * z * z;
    const double outer = 4.0 / 3.0 * t * t * t, d_outer = -4.0 * t * t;
    const bool in = z <= 0.5, out = z <= 1.0;
    return {in ? inner : (out ? outer : 0.0), in ? d_inner : (out ? d_outer : 0.0)};
}

/// Quintic B-spline, SPEC.md §7.1 (eq 5.12): C4, support z < 1.
inline KernelValue quintic_bspline(double z) {
    if (z >= 1.0) return {0.0, 0.0};
    auto p5 = [](double t) { const double t2 = t * t; return t2 * t2 * t; };
    auto p4 = [](double t) { const double t2 = t * t; return t2 * t2; };
    const double t1 = 3.0 - 3.0 * z, t2 = 2.0 - 3.0 * z, t3 = 1.0 - 3.0 * z;
    if (z < 1.0 / 3.0)
        return {p5(t1) - 6.0 * p5(t2) + 15.0 * p5(t3), -15.0 * (p4(t1) - 6.0 * p4(t2) + 15.0 * p4(t3))};
    if (z < 2.0 / 3.0) return {p5(t1) - 6.0 * p5(t2), -15.0 * (p4(t1) - 6.0 * p4(t2))};
    return {p5(t1), -15.0 * p4(t1)};
}

inline KernelValue bspline(KernelKind kind, double z) {
    return kind == KernelKind::CubicBSpline ? cubic_bspline(z) : quintic_bspline(z);
}

/// Box kernel Phi = prod_i phi(|dx_i| / a_i) and its gradient dPhi/dx_i
/// (SPEC.md §7.1 "Box"); dx = x - x_I. Returns 0 (and a zero gradient) outside.
template <int Dim>
inline double box_kernel(KernelKind kind, const double* dx, const double* a, double* grad) {
    KernelValue k[Dim];
    for (int i = 0; i < Dim; ++i) {
        k[i] = bspline(kind, std::abs(dx[i]) / a[i]);
        k[i].dphi *= (dx[i] >= 0.0 ? 1.0 : -1.0) / a[i];  // d/dx_i of phi(|dx_i|/a_i)
    }
    double phi = 1.0;
    for (int i = 0; i < Dim; ++i) phi *= k[i].phi;
    if (grad) {
        for (int i = 0; i < Dim; ++i) {
            double g = k[i].dphi;
            for (int j = 0; j < Dim; ++j)
                if (j != i) g *= k[j].phi;
            grad[i] = g;
        }
    }
    return phi;
}

/// Radial kernel Phi = phi(|dx| / a) and its gradient (SPEC.md §7.1 "Radial").
template <int Dim>
inline double radial_kernel(KernelKind kind, const double* dx, double a, double* grad) {
    double r2 = 0.0;
    for (int i = 0; i < Dim; ++i) r2 += dx[i] * dx[i];
    const double r = std::sqrt(r2);
    const KernelValue k = bspline(kind, r / a);
    if (grad) {
        // dphi/dz = 0 at z = 0 for both splines, so the r = 0 limit is 0.
        const double f = r > 0.0 ? k.dphi / (a * r) : 0.0;
        for (int i = 0; i < Dim; ++i) grad[i] = f * dx[i];
    }
    return k.phi;
}

}  // namespace myoscale::meshfree
