// Huxley two-state cross-bridge model (SPEC.md §5; dissertation §3.1.5, §4.1,
// eqs 3.15–3.22, 4.1–4.12).
//
// The bond distribution n(x, t) on a bounded x-domain obeys (eq 4.2 with the
// two-path rates of eq 3.19 and the [A] couplings of eqs 3.20–3.21)
//
//   ∂n/∂t − v(t) ∂n/∂x = a(x, t) − b(x, t) n,
//
//   F = f + g′ (attachment),  G = f′ + g (detachment),
//   strong:  a = α p F,  b = α F + G
//   loose:   a = α p F,  b = F + G
//
// which is eq 4.2 for α = p = 1, f′ = g′ = 0. Everything the solvers need is
// this linear source a − b n, so the kernels below work on (a, b).
//
// Grids (§5.2): nodes x_k = k Δx for integer k in [k_lo, k_hi], computed from
// the integer (never by accumulating Δx) so x = 0 and x = r are nodes when
// r/Δx is an integer; for the SPEC grid this is x_m = (m − 250) Δx.
#pragma once

#include <vector>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/progress.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::crossbridge {

/// [A] (§5.1) form of the detachment rate for x > r.
enum class G3Form {
    Linear,        ///< g = g1 x/r + g3 (x/r − 1)   (SPEC default)
    Proportional,  ///< g = g3 x/r                  (the alternative)
};

/// [A] (§5.1, eqs 3.20–3.21) coupling of activation α and overlap p.
enum class Coupling { Strong, Loose };

/// Rate constants of §5.1 (1/s; x normalised by r). Source: SPEC.md §5.1,
/// dissertation eqs 4.3–4.4 (Zahalak's form) and eq 3.19 (two-path form).
struct HuxleyParameters {
    double f1 = 43.3;   ///< attachment slope on 0 <= x <= r (1/s)
    double g1 = 4.0;    ///< detachment slope on 0 <= x <= r (1/s)
    double g2 = 85.0;   ///< detachment for x < 0 (1/s)
    double g3 = 10.0;   ///< extra detachment for x > r (1/s)
    double r = 1.0;     ///< attachment range (normalised length)
    double f_prime = 0.0;  ///< f′: reverse rate of path 1 (eq 3.19, constant, 1/s)
    double g_prime = 0.0;  ///< g′: reverse rate of path 2 (eq 3.19, constant, 1/s)
    G3Form g3_form = G3Form::Linear;
    Coupling coupling = Coupling::Strong;
    double huxley_C = 1.0;  ///< C = m s K/(2L) of eq 3.16 (force per unit moment)
};

/// The one declaration of the rate constants (model "huxley"; the two choices
/// g3_form and coupling are not numbers and live outside the table).
const StructTable<HuxleyParameters>& huxley_parameter_table();

/// Range check by the table: negative or non-finite rates, r <= 0, C < 0 are refused.
void validate(const HuxleyParameters& p);

/// Attachment rate f(x) (eq 4.3): f1 x/r on the closed interval [0, r].
inline double huxley_f(double x, const HuxleyParameters& p) {
    return (x >= 0.0 && x <= p.r) ? p.f1 * x / p.r : 0.0;
}

/// Detachment rate g(x) (eq 4.4); x > r per the [A] g3_form.
inline double huxley_g(double x, const HuxleyParameters& p) {
    if (x < 0.0) return p.g2;
    if (x <= p.r) return p.g1 * x / p.r;
    return p.g3_form == G3Form::Linear ? p.g1 * x / p.r + p.g3 * (x / p.r - 1.0) : p.g3 * x / p.r;
}

/// Source coefficients a(x) = α p F and b(x) of the header comment.
struct SourceCoefficients {
    double a;
    double b;
};
inline SourceCoefficients source_coefficients(double x, const HuxleyParameters& p, double alpha,
                                              double overlap) {
    const double F = huxley_f(x, p) + p.g_prime;
    const double G = p.f_prime + huxley_g(x, p);
    const double c = p.coupling == Coupling::Strong ? alpha : 1.0;
    return {alpha * overlap * F, c * F + G};
}

/// Overlap factor p(l) of eq 3.22 [R], l = l_s/l_opt, clipped to [0, 1].
double overlap_factor(double l);

/// max over x in [x_min, x_max] of b(x) (= max(f + g) for α = 1, f′ = g′ = 0).
/// The rates are piecewise linear, so the maximum is at an interval end
/// (both one-sided limits at the jumps x = 0 and x = r are taken).
double max_total_rate(const HuxleyParameters& p, double alpha, double x_min, double x_max);

/// Stability bounds (§5.2).
/// FTFS, von Neumann at the odd–even mode: Δt <= 2/(2|v|/Δx + max b).
double ftfs_stability_bound(double dx, double v_abs, double max_rate);
/// CFL reference Δt <= Δx/|v| (infinite for v = 0).
double cfl_reference_step(double dx, double v_abs);
/// Characteristic line: |1 − Δt b| <= 1, i.e. Δt <= 2/max b.
double characteristic_stability_bound(double max_rate);

/// A uniform grid x_k = k dx, k = k_lo..k_hi (from integers).
struct UniformGrid {
    double dx;
    Index k_lo;
    Index k_hi;
    Index size() const { return k_hi - k_lo + 1; }
    double x(Index i) const { return static_cast<double>(k_lo + i) * dx; }
};
/// Grid on [x_min, x_max]; both must be integer multiples of dx (InputError).
UniformGrid make_grid(double dx, double x_min, double x_max);
VectorXd grid_nodes(const UniformGrid& g);

/// Q0, Q1, Q2 = ∫ x^i n dx by the trapezoidal rule on the (increasing) x.
struct Moments {
    double q0 = 0.0, q1 = 0.0, q2 = 0.0;
};
Moments trapezoid_moments(const double* x, const double* n, Index size);

/// Time-dependent drive: v per step (size 1 = constant, or N), α per time
/// level (size 1 = constant, or N + 1; step j uses α(t_j), SPEC.md §0).
struct Drive {
    std::vector<double> v;
    std::vector<double> alpha;
    double overlap = 1.0;
    double v_at(Index j) const { return v.size() == 1 ? v[0] : v[static_cast<size_t>(j)]; }
    double alpha_at(Index j) const { return alpha.size() == 1 ? alpha[0] : alpha[static_cast<size_t>(j)]; }
};

/// Step options shared by both explicit solvers.
struct StepOptions {
    double dt = 0.001;
    Index steps = 0;               ///< N = round(T/Δt), SPEC.md §0
    bool allow_unstable = false;   ///< run above the bound instead of throwing StabilityError
    Index record_every = 0;        ///< snapshot every k steps (0: none; the last state is always kept)
};

/// The grid of a run: nodes x_k = k dx on [x_min, x_max] (see make_grid).
struct GridOptions {
    double dx = 0.02;
    double x_min = -5.0;
    double x_max = 5.0;
};

/// History of a run. Arrays per time level stop at the last finite state: if
/// the state (inside the domain) or its moments turned non-finite at step s, diverged = true,
/// diverged_at_step = s, steps_done = s − 1 and `n` is the state at t_{s−1}.
/// An interrupt (or progress returning false) stops the run after a complete
/// step: every array ends at steps_done < steps_requested, and after an
/// interrupt interrupted = true.
struct HuxleyRun {
    VectorXd x;           ///< node positions (FTFS) or output positions at the last level (CL)
    VectorXd n;           ///< state at the last finite level
    VectorXd t;           ///< time levels 0..steps_done
    VectorXd max_abs_n;   ///< max |n| per level (over positions inside the domain)
    VectorXd max_n;       ///< max n per level
    VectorXd q0, q1, q2;  ///< moments per level (trapezoid)
    VectorXd force;       ///< σ = C α Q1 per level (eq 3.16)
    VectorXd stiffness;   ///< k = C Q0 per level (eq 3.17)
    RowMatrixXd snapshots;  ///< FTFS: one row per recorded level
    VectorXd snapshot_t;
    Index steps_requested = 0;
    Index steps_done = 0;
    bool diverged = false;
    Index diverged_at_step = -1;
    bool interrupted = false;
    double stability_bound = 0.0;
    bool above_bound = false;
};

/// FTFS upwind scheme (eq 4.5) for any v(t): the upwind side and the inflow
/// boundary (n = 0) follow the sign of v at each step (v > 0: x_max; v < 0:
/// x_min; v = 0: node-wise forward Euler, no inflow). n0 has grid.size() entries.
/// The history is refused above the memory budget (require_memory) before the
/// run; the loop polls for interrupts and calls progress(done, steps).
HuxleyRun solve_ftfs(const HuxleyParameters& p, const UniformGrid& grid, const Drive& drive,
                     const StepOptions& opt, const VectorXd& n0, const ProgressFn& progress = nullptr);

/// Characteristic-line scheme (eqs 4.6–4.9) for constant v: feet
/// x0_m = x_lo + (m + ¼)Δx up to x_hi, with [x_lo, x_hi] = [x_min, x_max]
/// extended by vT on the inflow side; positions x0_m − v (jΔt) from integer j;
/// Z = 0 until the position has entered the domain, frozen after it left.
/// The output n is at the positions x0_m − v T inside [x_min, x_max].
HuxleyRun solve_characteristic(const HuxleyParameters& p, const UniformGrid& grid, const Drive& drive,
                               const StepOptions& opt, const ProgressFn& progress = nullptr);

/// Analytic steady state (eq 4.10, generalised to α, p, both couplings;
/// requires f′ = g′ = 0). v > 0: shortening (eq 4.10). v = 0: the isometric
/// fixed point a/b (0 where b = 0). v < 0: lengthening, inflow at x_min
/// (derived here, not in the dissertation): n = 0 for x < 0,
/// A′[1 − exp(−φ′x²/(|v| r²))] on [0, r], then decaying by exp(−∫_r^x g/|v|).
double steady_state(double x, double v, const HuxleyParameters& p, double alpha, double overlap);

/// Analytic moments of the shortening steady state on the infinite domain
/// (v >= 0): Q1 of eq 4.11 and Q0 = ∫ n_s dx (via ∫_0^1 e^{β(s²−1)} ds by
/// graded Gauss–Legendre quadrature, exact to round-off).
double q1_steady(double v, const HuxleyParameters& p, double alpha, double overlap);
double q0_steady(double v, const HuxleyParameters& p, double alpha, double overlap);

/// V_max: the root of Q1(v) (bisection to round-off).
double max_shortening_velocity(const HuxleyParameters& p);

/// Isometric solution (eq 4.12): n = a/b + (n0 − a/b) e^{−b t}.
double isometric_solution(double x, double t, double n0, const HuxleyParameters& p, double alpha,
                          double overlap);

/// ∫_0^1 exp(β (s² − 1)) ds for β >= 0 (used by q0_steady).
double gauss_exp_integral(double beta);

/// Bytes of the history of a run: `levels` time levels of the per-level
/// arrays, `snapshot_values` snapshot entries, `work` doubles of state.
double huxley_run_bytes(Index levels, double snapshot_values, double work);

}  // namespace myoscale::crossbridge
