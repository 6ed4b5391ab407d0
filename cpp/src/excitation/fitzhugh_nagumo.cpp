// FitzHugh-Nagumo parameters, rest state, frozen roots, stability bounds and
// the Neumann heat matrix and eigenvalue kernels (SPEC.md §1.3).
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::excitation {

const StructTable<FhnParameters>& fhn_parameter_table() {
    // The one declaration of the FHN parameters (SPEC.md §1.3); defaults are set S1.
    static const StructTable<FhnParameters> table = [] {
        const std::string src = "SPEC.md §1.3";
        StructTable<FhnParameters> t("fhn", "FitzHugh-Nagumo excitation, dimensionless V and W (model units)", src);
        t.add(&FhnParameters::c1, "c1", "length^2/time", "diffusion coefficient", src, at_least(0.0))
            .add(&FhnParameters::c2, "c2", "1/time", "linear reaction coefficient", src)
            .add(&FhnParameters::c3, "c3", "1/time", "cubic reaction coefficient (bounds the reaction)", src,
                 greater_than(0.0))
            .add(&FhnParameters::c4, "c4", "1/time", "V-W coupling", src)
            .add(&FhnParameters::c5, "c5", "time", "recovery time scale", src, greater_than(0.0))
            .add(&FhnParameters::a, "a", "1", "recovery offset", src)
            .add(&FhnParameters::b, "b", "1", "recovery damping", src)
            .with_set("S1", "cable (§4.3/4.4), tree (§8.1)", "SPEC.md §1.3 set S1",
                      {{"c1", 1}, {"c2", 1}, {"c3", 1}, {"c4", 1}, {"c5", 12.5}})
            .with_set("S2", "phase plane (§4.4; FitzHugh's BVP, c = 3)", "SPEC.md §1.3 set S2",
                      {{"c1", 3}, {"c2", 3}, {"c3", 3}, {"c4", 3}, {"c5", 3}})
            .with_set("S3", "S1 sped up tenfold, t in ms (§8.5)", "SPEC.md §1.3 set S3",
                      {{"c1", 10}, {"c2", 10}, {"c3", 10}, {"c4", 10}, {"c5", 1.25}});
        return t;
    }();
    return table;
}

FhnParameters fhn_parameter_set(const std::string& name) { return fhn_parameter_table().from_set(name); }

void validate(const FhnParameters& p) { fhn_parameter_table().validate(p); }

// ------------------------------------------------------------------ roots

std::vector<double> real_cubic_roots(double k3, double k2, double k1, double k0) {
    if (!(std::isfinite(k3) && std::isfinite(k2) && std::isfinite(k1) && std::isfinite(k0)) || k3 == 0.0)
        throw InputError("real_cubic_roots: coefficients must be finite with a non-zero cubic term");
    // Monic x^3 + A x^2 + B x + C, then depressed t^3 + p t + q with x = t - A/3.
    const double A = k2 / k3, B = k1 / k3, C = k0 / k3;
    const double p = B - A * A / 3.0;
    const double q = 2.0 * A * A * A / 27.0 - A * B / 3.0 + C;
    const double disc = q * q / 4.0 + p * p * p / 27.0;
    std::vector<double> roots;
    const double pi = std::acos(-1.0);
    if (disc < 0.0) {  // three distinct real roots: trigonometric form
        const double r = 2.0 * std::sqrt(-p / 3.0);
        const double phi = std::acos(std::clamp(3.0 * q / (p * r), -1.0, 1.0));
        for (int k = 0; k < 3; ++k) roots.push_back(r * std::cos((phi - 2.0 * pi * k) / 3.0) - A / 3.0);
    } else {
        const double s = std::sqrt(disc);
        const double t = std::cbrt(-q / 2.0 + s) + std::cbrt(-q / 2.0 - s);
        roots.push_back(t - A / 3.0);
        if (disc == 0.0 && p != 0.0) {  // double root
            const double d = -std::cbrt(-q / 2.0) - A / 3.0;
            roots.push_back(d);
            roots.push_back(d);
        }
    }
    // Newton polish: the closed forms lose digits when roots are close.
    for (double& x : roots) {
        for (int it = 0; it < 4; ++it) {
            const double f = ((k3 * x + k2) * x + k1) * x + k0;
            const double df = (3.0 * k3 * x + 2.0 * k2) * x + k1;
            if (df == 0.0) break;
            x -= f / df;
        }
    }
    std::sort(roots.begin(), roots.end());
    return roots;
}

FhnState rest_state(const FhnParameters& p) {
    validate(p);
    if (p.b == 0.0) throw InputError("rest_state: b must be non-zero (W = (a - V)/b)");
    // f(V, (a - V)/b) = -c3/3 V^3 + (c2 - c4/b) V + c4 a/b
    const auto r = real_cubic_roots(-p.c3 / 3.0, 0.0, p.c2 - p.c4 / p.b, p.c4 * p.a / p.b);
    if (r.size() != 1)
        throw InputError("rest_state: these parameters have " + std::to_string(r.size()) +
                         " equilibria; the rest state is not unique");
    return {r[0], (p.a - r[0]) / p.b};
}

std::array<double, 3> frozen_roots(const FhnParameters& p, double w_frozen) {
    validate(p);
    require_finite("w_frozen", w_frozen);
    const auto r = real_cubic_roots(-p.c3 / 3.0, 0.0, p.c2, p.c4 * w_frozen);
    if (r.size() != 3 || r[0] == r[1] || r[1] == r[2])
        throw InputError("frozen_roots: f(V, " + format_number(w_frozen) +
                         ") = 0 does not have three distinct real roots (no bistable front)");
    return {r[0], r[1], r[2]};
}

double front_speed_frozen(const FhnParameters& p, double w_frozen) {
    const auto r = frozen_roots(p, w_frozen);
    return std::sqrt(p.c1 * p.c3 / 6.0) * std::abs(r[0] + r[2] - 2.0 * r[1]);
}

// ------------------------------------------------------------------ bounds

double heat_equation_dt(double c1, double dx) {
    require_positive("c1", c1);
    require_positive("dx", dx);
    return dx * dx / (2.0 * c1);
}

double max_abs_reaction_derivative(const FhnParameters& p, double v_lo, double v_hi) {
    require_finite("v_lo", v_lo);
    require_finite("v_hi", v_hi);
    if (!(v_lo <= v_hi))
        throw InputError("V range must have v_lo <= v_hi, got [" + format_number(v_lo) + ", " +
                         format_number(v_hi) + "]");
    // c2 - c3 V^2 is a parabola: its extremes on [lo, hi] are at the ends and at V = 0.
    double m = std::max(std::abs(fhn_reaction_dv(p, v_lo)), std::abs(fhn_reaction_dv(p, v_hi)));
    if (v_lo <= 0.0 && 0.0 <= v_hi) m = std::max(m, std::abs(p.c2));
    return m;
}

double ftcs_stability_bound(double c1, double dx, double max_abs_fprime) {
    require_nonnegative("c1", c1);
    require_positive("dx", dx);
    require_nonnegative("max_abs_fprime", max_abs_fprime);
    // Most negative eigenvalue of I + dt(c1 Lap_N + diag f'): 1 - dt(4 c1/dx^2 + max|f'|) >= -1.
    const double rate = 4.0 * c1 / (dx * dx) + max_abs_fprime;
    return rate > 0.0 ? 2.0 / rate : INFINITY;  // no diffusion and f' = 0: no bound
}

namespace {
/// Number of eigenvalues < x of the symmetric tridiagonal (d, e) (Sturm count via LDL^T).
Index sturm_count_below(const std::vector<double>& d, const std::vector<double>& e, double x) {
    Index count = 0;
    double q = d[0] - x;
    const double tiny = std::numeric_limits<double>::min() * 1e10;
    for (size_t i = 0;; ++i) {
        if (q == 0.0) q = -tiny;
        if (q < 0.0) ++count;
        if (i + 1 >= d.size()) break;
        q = d[i + 1] - x - e[i] * e[i] / q;
    }
    return count;
}
}  // namespace

double symmetric_tridiagonal_min_eigenvalue(const std::vector<double>& d, const std::vector<double>& e) {
    if (d.empty()) throw InputError("symmetric_tridiagonal_min_eigenvalue: empty matrix");
    if (e.size() + 1 != d.size())
        throw InputError("symmetric_tridiagonal_min_eigenvalue: off-diagonal must have " +
                         std::to_string(d.size() - 1) + " entries, got " + std::to_string(e.size()));
    // Gershgorin interval brackets the whole spectrum.
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (size_t i = 0; i < d.size(); ++i) {
        const double r = (i > 0 ? std::abs(e[i - 1]) : 0.0) + (i + 1 < d.size() ? std::abs(e[i]) : 0.0);
        if (!std::isfinite(d[i]) || !std::isfinite(r))
            throw InputError("symmetric_tridiagonal_min_eigenvalue: non-finite entry at row " + std::to_string(i));
        lo = std::min(lo, d[i] - r);
        hi = std::max(hi, d[i] + r);
    }
    // Bisection on "at least one eigenvalue below x".
    for (int it = 0; it < 200 && hi - lo > 1e-15 * std::max(1.0, std::abs(lo) + std::abs(hi)); ++it) {
        const double mid = 0.5 * (lo + hi);
        if (sturm_count_below(d, e, mid) >= 1)
            hi = mid;
        else
            lo = mid;
    }
    return 0.5 * (lo + hi);
}

double btcs_min_eigenvalue(double c1, double dx, double dt, const double* fprime, Index n) {
    require_nonnegative("c1", c1);
    require_positive("dx", dx);
    require_positive("dt", dt);
    require_at_least("number of nodes", n, 2);
    const double mu = dt * c1 / (dx * dx);
    std::vector<double> d(n), e(n - 1, -mu);
    for (Index i = 0; i < n; ++i) {
        if (!std::isfinite(fprime[i]))
            throw InputError("fprime has a non-finite entry at index " + std::to_string(i));
        d[i] = 1.0 + 2.0 * mu - dt * fprime[i];
    }
    if (n == 2) {
        e[0] = -2.0 * mu;  // rows (-2, 2) and (2, -2): already symmetric
    } else {
        // S^-1 A S with S = diag(sqrt 2, 1, ..., 1, sqrt 2): end couplings become -sqrt(2) mu.
        e[0] = e[n - 2] = -std::sqrt(2.0) * mu;
    }
    return symmetric_tridiagonal_min_eigenvalue(d, e);
}

// ------------------------------------------------------------- tridiagonal

TridiagonalFactor neumann_heat_factor(Index n, double mu) {
    require_at_least("number of nodes", n, 2);
    require_nonnegative("mu", mu);
    // I - mu Lap_N (dx^2 absorbed in mu): diag 1 + 2 mu, off -mu, end rows -2 mu.
    std::vector<double> sub(n, -mu), diag(n, 1.0 + 2.0 * mu), sup(n, -mu);
    sup[0] = -2.0 * mu;
    sub[n - 1] = -2.0 * mu;
    return TridiagonalFactor(n, sub.data(), diag.data(), sup.data());
}

}  // namespace myoscale::excitation
