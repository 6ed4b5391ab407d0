// Huxley model: analytic steady states (eq 4.10), moments (eq 4.11), V_max
// and the isometric solution (eq 4.12), SPEC.md §5.2; see crossbridge/huxley.hpp.
//
// With f′ = g′ = 0 the source is a = α p f1 x/r, b = S x/r on [0, r], with
// S = α f1 + g1 (strong) or f1 + g1 (loose), so eq 4.10 holds with
//   A′ = α p f1 / S,   φ′ = S r / 2,
// which is A = f1/(f1 + g1), φ = (f1 + g1) r/2 for α = p = 1.
#include <array>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/crossbridge/huxley.hpp"

namespace myoscale::crossbridge {

namespace {

struct AttachedRegion {
    double A;    ///< plateau A′ of the attached fraction
    double phi;  ///< φ′ = S r/2
};

void require_single_path(const HuxleyParameters& p) {
    if (p.f_prime != 0.0 || p.g_prime != 0.0)
        throw InputError("the analytic steady state needs f_prime = g_prime = 0 (eq 4.2); got f_prime = " +
                         format_number(p.f_prime) + ", g_prime = " + format_number(p.g_prime) +
                         "; use a solver run instead");
}

void require_unit_range(const char* name, double x) {
    if (!(std::isfinite(x) && x >= 0.0 && x <= 1.0))
        throw InputError(std::string(name) + " must lie in [0, 1], got " + format_number(x));
}

AttachedRegion attached_region(const HuxleyParameters& p, double alpha, double overlap) {
    validate(p);
    require_single_path(p);
    require_unit_range("alpha", alpha);
    require_unit_range("overlap", overlap);
    const double S = (p.coupling == Coupling::Strong ? alpha : 1.0) * p.f1 + p.g1;
    const double num = alpha * overlap * p.f1;
    return {num > 0.0 ? num / S : 0.0, S * p.r / 2.0};
}

/// Γ(x) − Γ(r) with Γ′ = g on x > r (for the lengthening decay).
double detachment_integral_beyond_r(double x, const HuxleyParameters& p) {
    const double r = p.r;
    if (p.g3_form == G3Form::Linear)
        return (p.g1 + p.g3) * (x * x - r * r) / (2.0 * r) - p.g3 * (x - r);
    return p.g3 * (x * x - r * r) / (2.0 * r);
}

/// 20-point Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_20).
struct GaussLegendre {
    static constexpr int N = 20;
    std::array<double, N> x{}, w{};
    GaussLegendre() {
        const double pi = std::acos(-1.0);
        for (int i = 0; i < N; ++i) {
            double z = std::cos(pi * (i + 0.75) / (N + 0.5)), dp = 0.0;
            for (int it = 0; it < 100; ++it) {
                double p0 = 1.0, p1 = 0.0;
                for (int k = 1; k <= N; ++k) {
                    const double p2 = p1;
                    p1 = p0;
                    p0 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p2) / k;
                }
                dp = N * (z * p0 - p1) / (z * z - 1.0);
                const double dz = p0 / dp;
                z -= dz;
                if (std::abs(dz) < 1e-16) break;
            }
            x[i] = z;
            w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        }
    }
};

}  // namespace

double gauss_exp_integral(double beta) {
    require_nonnegative("beta", beta);
    // ∫_0^1 e^{β(s²−1)} ds. For large β the integrand is a boundary layer of
    // width 1/(2β) at s = 1, so the panels are graded geometrically toward 1:
    // [1 − 2^{−k}, 1 − 2^{−k−1}], k = 0..59 (the rest is below 2^{−60}).
    static const GaussLegendre gl;
    double sum = 0.0;
    for (int k = 0; k < 60; ++k) {
        const double a = 1.0 - std::ldexp(1.0, -k), b = 1.0 - std::ldexp(1.0, -k - 1);
        const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
        double panel = 0.0;
        for (int i = 0; i < GaussLegendre::N; ++i) {
            const double s = mid + half * gl.x[i];
            panel += gl.w[i] * std::exp(beta * (s - 1.0) * (s + 1.0));
        }
        sum += half * panel;
    }
    return sum;
}

double steady_state(double x, double v, const HuxleyParameters& p, double alpha, double overlap) {
    require_finite("x", x);
    require_finite("v", v);
    if (v == 0.0) {  // isometric fixed point a/b (0 where b = 0); any two-path rates
        validate(p);
        require_unit_range("alpha", alpha);
        require_unit_range("overlap", overlap);
        const SourceCoefficients s = source_coefficients(x, p, alpha, overlap);
        return s.b > 0.0 ? s.a / s.b : 0.0;
    }
    const AttachedRegion ar = attached_region(p, alpha, overlap);
    const double r = p.r;
    if (v > 0.0) {  // eq 4.10, inflow n = 0 from x > r
        if (x > r) return 0.0;
        if (x >= 0.0) return ar.A * (1.0 - std::exp((x * x / (r * r) - 1.0) * ar.phi / v));
        return ar.A * (1.0 - std::exp(-ar.phi / v)) * std::exp(p.g2 * x / v);
    }
    const double u = -v;  // lengthening: inflow n = 0 from x < 0
    if (x < 0.0) return 0.0;
    if (x <= r) return ar.A * (1.0 - std::exp(-ar.phi * x * x / (u * r * r)));
    const double at_r = ar.A * (1.0 - std::exp(-ar.phi / u));
    return at_r * std::exp(-detachment_integral_beyond_r(x, p) / u);
}

double q1_steady(double v, const HuxleyParameters& p, double alpha, double overlap) {
    require_nonnegative("v (eq 4.11 is for shortening)", v);
    const AttachedRegion ar = attached_region(p, alpha, overlap);
    const double r2 = p.r * p.r;
    if (v == 0.0 || ar.A == 0.0) return ar.A * r2 / 2.0;
    if (!(p.g2 > 0.0)) throw InputError("q1_steady needs g2 > 0 (the x < 0 tail is not integrable)");
    // eq 4.11 written as its two parts: ∫_0^r x n_s dx + ∫_{-∞}^0 x n_s dx.
    const double e = -std::expm1(-ar.phi / v);  // 1 − e^{−φ/v}
    return ar.A * r2 / 2.0 * (1.0 - (v / ar.phi) * e) - ar.A * e * (v / p.g2) * (v / p.g2);
}

double q0_steady(double v, const HuxleyParameters& p, double alpha, double overlap) {
    require_nonnegative("v", v);
    const AttachedRegion ar = attached_region(p, alpha, overlap);
    if (v == 0.0 || ar.A == 0.0) return ar.A * p.r;
    if (!(p.g2 > 0.0)) throw InputError("q0_steady needs g2 > 0 (the x < 0 tail is not integrable)");
    const double e = -std::expm1(-ar.phi / v);
    return ar.A * p.r * (1.0 - gauss_exp_integral(ar.phi / v)) + ar.A * e * v / p.g2;
}

double max_shortening_velocity(const HuxleyParameters& p) {
    validate(p);
    require_single_path(p);
    if (!(p.f1 > 0.0 && p.g2 > 0.0)) throw InputError("V_max needs f1 > 0 and g2 > 0");
    // Q1 > 0 for small v and Q1 ~ −v for large v: bracket, then bisect.
    double lo = 0.0, hi = 1.0;
    while (q1_steady(hi, p, 1.0, 1.0) > 0.0) {
        lo = hi;
        hi *= 2.0;
        if (hi > 1e12) throw SolverError("V_max: no sign change of Q1(v) below 1e12");
    }
    for (int it = 0; it < 200 && hi - lo > 4e-16 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (q1_steady(mid, p, 1.0, 1.0) > 0.0 ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
}

double isometric_solution(double x, double t, double n0, const HuxleyParameters& p, double alpha,
                          double overlap) {
    require_finite("x", x);
    require_nonnegative("t", t);
    require_finite("n0", n0);
    validate(p);
    require_unit_range("alpha", alpha);
    require_unit_range("overlap", overlap);
    const SourceCoefficients s = source_coefficients(x, p, alpha, overlap);
    const double fixed = s.b > 0.0 ? s.a / s.b : 0.0;
    if (s.b == 0.0) return n0 + s.a * t;  // no relaxation: n grows linearly (a = 0 here unless g′ > 0)
    return fixed + (n0 - fixed) * std::exp(-s.b * t);
}

}  // namespace myoscale::crossbridge
