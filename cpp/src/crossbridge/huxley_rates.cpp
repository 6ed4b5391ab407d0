// Huxley model: parameters, overlap factor, stability bounds, grids and
// moments (SPEC.md §5.1–§5.2); see crossbridge/huxley.hpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/crossbridge/huxley.hpp"

namespace myoscale::crossbridge {

const StructTable<HuxleyParameters>& huxley_parameter_table() {
    static const StructTable<HuxleyParameters> table = [] {
        StructTable<HuxleyParameters> t("huxley", "Huxley two-state cross-bridge rates (x normalised by r)",
                                        "SPEC.md §5.1; dissertation eqs 3.16-3.22, 4.3-4.4");
        t.add(&HuxleyParameters::f1, "f1", "1/s", "attachment slope, f = f1 x/r on 0 <= x <= r", "SPEC.md §5.1, eq 4.3",
              at_least(0.0))
            .add(&HuxleyParameters::g1, "g1", "1/s", "detachment slope, g = g1 x/r on 0 <= x <= r",
                 "SPEC.md §5.1, eq 4.4", at_least(0.0))
            .add(&HuxleyParameters::g2, "g2", "1/s", "detachment for x < 0", "SPEC.md §5.1, eq 4.4", at_least(0.0))
            .add(&HuxleyParameters::g3, "g3", "1/s", "extra detachment for x > r", "SPEC.md §5.1, eq 4.4 [A]",
                 at_least(0.0))
            .add(&HuxleyParameters::r, "r", "1", "attachment range (x normalised)", "SPEC.md §5.1", greater_than(0.0))
            .add(&HuxleyParameters::f_prime, "f_prime", "1/s", "f': reverse rate of path 1 (two-path form), constant",
                 "SPEC.md §5.1, eq 3.19", at_least(0.0))
            .add(&HuxleyParameters::g_prime, "g_prime", "1/s", "g': reverse rate of path 2 (two-path form), constant",
                 "SPEC.md §5.1, eq 3.19", at_least(0.0))
            .add(&HuxleyParameters::huxley_C, "huxley_C", "force per unit moment",
                 "C = m s K/(2L): sigma = C alpha Q1, k = C Q0", "SPEC.md §5.1, eq 3.16", at_least(0.0))
            .with_set("spec", "the SPEC.md §5.1 rates (the defaults)", "SPEC.md §5.1, dissertation eqs 4.3-4.4", {});
        return t;
    }();
    return table;
}

void validate(const HuxleyParameters& p) { huxley_parameter_table().validate(p); }

double overlap_factor(double l) {
    require_finite("l (sarcomere length / optimal length)", l);
    // eq 3.22 [R]: parabola on the ascending limb, line on the descending limb.
    const double p = l <= 1.0 ? 1.0 - 6.25 * (l - 1.0) * (l - 1.0) : 1.0 - 1.25 * (l - 1.0);
    return std::clamp(p, 0.0, 1.0);
}

double max_total_rate(const HuxleyParameters& p, double alpha, double x_min, double x_max) {
    // b is piecewise linear with jumps at 0 and r: its maximum over the domain
    // is at an interval end, taking both one-sided limits at the jumps.
    const double inf = std::numeric_limits<double>::infinity();
    const double candidates[] = {x_min,
                                 x_max,
                                 std::nextafter(0.0, -inf),
                                 0.0,
                                 p.r,
                                 std::nextafter(p.r, inf)};
    double best = 0.0;
    for (double x : candidates)
        if (x >= x_min && x <= x_max) best = std::max(best, source_coefficients(x, p, alpha, 1.0).b);
    return best;
}

double ftfs_stability_bound(double dx, double v_abs, double max_rate) {
    require_positive("dx", dx);
    require_nonnegative("|v|", v_abs);
    require_nonnegative("max rate", max_rate);
    const double denom = 2.0 * v_abs / dx + max_rate;
    return denom > 0.0 ? 2.0 / denom : std::numeric_limits<double>::infinity();
}

double cfl_reference_step(double dx, double v_abs) {
    require_positive("dx", dx);
    require_nonnegative("|v|", v_abs);
    return v_abs > 0.0 ? dx / v_abs : std::numeric_limits<double>::infinity();
}

double characteristic_stability_bound(double max_rate) {
    require_nonnegative("max rate", max_rate);
    return max_rate > 0.0 ? 2.0 / max_rate : std::numeric_limits<double>::infinity();
}

namespace {
/// k with k dx == value to 1e-9 relative to a node spacing, else InputError.
Index grid_index(const char* name, double value, double dx) {
    require_finite(name, value);
    const double q = value / dx;
    const double k = std::round(q);
    if (std::abs(q - k) > 1e-9 * std::max(1.0, std::abs(q)))
        throw InputError(std::string(name) + " = " + format_number(value) +
                         " must be an integer multiple of dx = " + format_number(dx) +
                         " (SPEC.md §5.2: nodes are k*dx from integer k)");
    return static_cast<Index>(k);
}
}  // namespace

UniformGrid make_grid(double dx, double x_min, double x_max) {
    require_positive("dx", dx);
    const Index lo = grid_index("x_min", x_min, dx);
    const Index hi = grid_index("x_max", x_max, dx);
    if (hi - lo < 1)
        throw InputError("x_max (" + format_number(x_max) + ") must exceed x_min (" + format_number(x_min) +
                         ") by at least one dx");
    // A run keeps about eight arrays of doubles on the grid (state, rates, weights).
    require_memory("Huxley grid of " + std::to_string(hi - lo + 1) + " nodes (dx = " + format_number(dx) + ")",
                   64.0 * static_cast<double>(hi - lo + 1));
    return {dx, lo, hi};
}

VectorXd grid_nodes(const UniformGrid& g) {
    VectorXd x(g.size());
    for (Index i = 0; i < g.size(); ++i) x[i] = g.x(i);
    return x;
}

Moments trapezoid_moments(const double* x, const double* n, Index size) {
    Moments m;
    for (Index i = 0; i + 1 < size; ++i) {
        const double h = 0.5 * (x[i + 1] - x[i]);
        const double a = x[i] * n[i], b = x[i + 1] * n[i + 1];
        m.q0 += h * (n[i] + n[i + 1]);
        m.q1 += h * (a + b);
        m.q2 += h * (x[i] * a + x[i + 1] * b);
    }
    return m;
}

}  // namespace myoscale::crossbridge
