// Hodgkin-Huxley kernels: parameters, rates, gates, Thomas solve and one
// backward-Euler cable step (SPEC.md §1.2, eqs 4.13-4.30).
#include "myoscale/excitation/hodgkin_huxley.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/tridiagonal.hpp"
#include "myoscale/core/validate.hpp"

// The gate/assembly pass (update_gates_and_assemble) is the cable's hot loop
// and vectorizes; on x86-64 Linux with GCC it is compiled for AVX-512, AVX2 and
// the portable baseline, and the loader picks the widest the CPU has (1.5x
// over the baseline build on the HH-1 (b) run). On one machine the loader
// always picks the same clone, so runs stay reproducible bit for bit; across
// CPUs the last bits can differ (the wider clones may contract to FMA), as
// they would with -march=native. MYOSCALE_NO_TARGET_CLONES turns this off.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__) && \
    !defined(MYOSCALE_NO_TARGET_CLONES)
#define MYOSCALE_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define MYOSCALE_SIMD_CLONES
#endif

namespace myoscale::excitation {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

const StructTable<HhParameters>& hh_parameter_table() {
    // The one declaration of the HH parameters (SPEC.md §1.2 table, dissertation §4.2).
    static const StructTable<HhParameters> table = [] {
        const std::string src = "SPEC.md §1.2 (dissertation §4.2)";
        StructTable<HhParameters> t("hh", "Hodgkin-Huxley cable; V in mV relative to rest", src);
        t.add(&HhParameters::C, "C", "uF/cm^2", "membrane capacitance", src, greater_than(0.0))
            .add(&HhParameters::E_Na, "E_Na", "mV", "sodium reversal potential (rest = 0)", src)
            .add(&HhParameters::E_K, "E_K", "mV", "potassium reversal potential", src)
            .add(&HhParameters::E_L, "E_L", "mV",
                 "leak reversal potential as printed (10.5989 gives zero resting current)", src)
            .add(&HhParameters::g_Na, "g_Na", "mS/cm^2", "maximal sodium conductance", src, at_least(0.0))
            .add(&HhParameters::g_K, "g_K", "mS/cm^2", "maximal potassium conductance", src, at_least(0.0))
            .add(&HhParameters::g_L, "g_L", "mS/cm^2", "leak conductance", src, at_least(0.0))
            .add(&HhParameters::a, "a", "cm", "fibre radius", src, greater_than(0.0))
            .add(&HhParameters::R, "R", "ohm cm", "specific axial resistance as printed", src, greater_than(0.0))
            .add(&HhParameters::cable_unit_factor, "cable_unit_factor", "1",
                 "u in kappa = u a/(2R): 1 reads R in kOhm cm (travelling wave), 1000 in Ohm cm",
                 "SPEC.md §1.2 [A]", greater_than(0.0))
            .with_set("printed", "the §1.2 table as printed (HH-1)", "SPEC.md §1.2", {})
            .with_set("literal_ohm_cm", "R read literally in Ohm cm, u = 1000 (HH-2: no wave)", "SPEC.md §1.2 HH-2",
                      {{"cable_unit_factor", 1000.0}})
            .with_set("zero_rest_current", "E_L = 10.5989 mV, zero resting current", "SPEC.md §1.2",
                      {{"E_L", kZeroRestE_L}});
        return t;
    }();
    return table;
}

void validate(const HhParameters& p) { hh_parameter_table().validate(p); }

double cable_kappa(const HhParameters& p) { return p.cable_unit_factor * p.a / (2.0 * p.R); }

// --- rates ---------------------------------------------------------------------

double exprel_inverse(double x) {
    // x/expm1(x) stays accurate near 0 but is 0/0 at exactly 0; the series
    // 1 - x/2 + x^2/12 (next term x^4/720) is exact to rounding for
    // |x| < 1e-4 and makes the removable singularity continuous.
    if (std::abs(x) < 1e-4) return 1.0 - 0.5 * x + x * x / 12.0;
    return x / std::expm1(x);
}

// alpha_n = 0.01(10 - V)/(exp((10 - V)/10) - 1) = 0.1 * x/(e^x - 1), x = (10 - V)/10.
double alpha_n(double V) { return 0.1 * exprel_inverse((10.0 - V) / 10.0); }
double beta_n(double V) { return 0.125 * std::exp(-V / 80.0); }
// alpha_m = 0.1(25 - V)/(exp((25 - V)/10) - 1) = 1.0 * x/(e^x - 1), x = (25 - V)/10.
double alpha_m(double V) { return exprel_inverse((25.0 - V) / 10.0); }
double beta_m(double V) { return 4.0 * std::exp(-V / 18.0); }
double alpha_h(double V) { return 0.07 * std::exp(-V / 20.0); }
double beta_h(double V) { return 1.0 / (std::exp((30.0 - V) / 10.0) + 1.0); }

GateRates gate_rates_reference(double V) {
    return {alpha_n(V), beta_n(V), alpha_m(V), beta_m(V), alpha_h(V), beta_h(V)};
}

namespace {

// The six exponentials of the rates are powers of one: with b = exp(-V/720)
// (720 = lcm(80, 18)), exp(-V/80) = b^9, exp(-V/18) = b^40, exp(-V/20) = b^36
// and exp(-V/10) = b^72. b comes from a Taylor polynomial (no libm call, so
// array loops vectorize) on |V| <= kTaylorRange and from std::exp elsewhere;
// the products cost at most ~40 ulp (~1e-14 relative). Tests hold the fused
// rates to the one-function-per-rate reference to 1e-12.
constexpr double kTaylorRange = 180.0;  // mV: |V/720| <= 0.25, beyond any physiological voltage

// exp(y) for |y| <= 0.25: Taylor to y^12 (truncation 0.25^13/13! < 3e-18).
inline double exp_taylor(double y) {
    double p = 1.0 / 479001600.0;  // 1/12!
    p = p * y + 1.0 / 39916800.0;
    p = p * y + 1.0 / 3628800.0;
    p = p * y + 1.0 / 362880.0;
    p = p * y + 1.0 / 40320.0;
    p = p * y + 1.0 / 5040.0;
    p = p * y + 1.0 / 720.0;
    p = p * y + 1.0 / 120.0;
    p = p * y + 1.0 / 24.0;
    p = p * y + 1.0 / 6.0;
    p = p * y + 0.5;
    p = p * y + 1.0;
    return p * y + 1.0;
}

inline double rate_base(double V) {
    return std::abs(V) <= kTaylorRange ? exp_taylor(-V / 720.0) : std::exp(-V / 720.0);
}

// x/(e^x - 1) given e^x, with the Taylor series near the removable
// singularity x = 0, where e^x - 1 cancels (the quotient's relative error is
// about 1e-15/|x|, <= 1e-13 outside |x| < 1e-2; the series' truncation error
// inside is below x^8/1209600 < 1e-22).
inline double exprel_inverse_from_exp(double x, double ex) {
    if (std::abs(x) < 1e-2) {
        const double x2 = x * x;
        return 1.0 - 0.5 * x + x2 * (1.0 / 12.0 - x2 * (1.0 / 720.0 - x2 / 30240.0));
    }
    return x / (ex - 1.0);
}

constexpr double kE1 = 2.718281828459045235;   // e^1:   exp((10 - V)/10) = e     exp(-V/10)
constexpr double kE25 = 12.18249396070347343;  // e^2.5: exp((25 - V)/10) = e^2.5 exp(-V/10)
constexpr double kE3 = 20.08553692318766774;   // e^3:   exp((30 - V)/10) = e^3   exp(-V/10)

/// Nodes where the vectorized pass is not accurate: near the singular points
/// of alpha_n (V = 10) and alpha_m (V = 25), and outside the Taylor range.
inline bool needs_exact_rates(double V) {
    return !(std::abs(V) <= kTaylorRange) || std::abs(10.0 - V) < 0.1 || std::abs(25.0 - V) < 0.1;
}

inline GateRates rates_from_base(double V, double b) {
    const double b2 = b * b, b4 = b2 * b2, b8 = b4 * b4, b16 = b8 * b8, b32 = b16 * b16;
    const double e80 = b8 * b;     // b^9  = exp(-V/80)
    const double e18 = b32 * b8;   // b^40 = exp(-V/18)
    const double e20 = b32 * b4;   // b^36 = exp(-V/20)
    const double e10 = e20 * e20;  // b^72 = exp(-V/10)
    GateRates r;
    r.alpha_n = 0.1 * exprel_inverse_from_exp((10.0 - V) / 10.0, kE1 * e10);
    r.beta_n = 0.125 * e80;
    r.alpha_m = exprel_inverse_from_exp((25.0 - V) / 10.0, kE25 * e10);
    r.beta_m = 4.0 * e18;
    r.alpha_h = 0.07 * e20;
    r.beta_h = 1.0 / (kE3 * e10 + 1.0);
    return r;
}

}  // namespace

GateRates gate_rates(double V) { return rates_from_base(V, rate_base(V)); }

Gates gate_equilibrium(double V) {
    const GateRates r = gate_rates(V);
    return {r.alpha_n / (r.alpha_n + r.beta_n), r.alpha_m / (r.alpha_m + r.beta_m),
            r.alpha_h / (r.alpha_h + r.beta_h)};
}

double ionic_current(const HhParameters& p, double V, const Gates& g) {
    const double n2 = g.n * g.n;
    return p.g_Na * g.m * g.m * g.m * g.h * (V - p.E_Na) + p.g_K * n2 * n2 * (V - p.E_K) + p.g_L * (V - p.E_L);
}

// --- Thomas ----------------------------------------------------------------------

// --- cable -----------------------------------------------------------------------

HhCableState resting_state(Index nodes) {
    require_at_least("nodes", nodes, 1);
    const Gates g = gate_equilibrium(0.0);
    HhCableState s;
    s.V = VectorXd::Zero(nodes);
    s.n = VectorXd::Constant(nodes, g.n);
    s.m = VectorXd::Constant(nodes, g.m);
    s.h = VectorXd::Constant(nodes, g.h);
    return s;
}

void StepWorkspace::resize(Index nodes) {
    for (VectorXd* v : {&sub, &sup, &diag, &rhs, &V_iter, &work, &n_new, &m_new, &h_new})
        if (v->size() != nodes) v->resize(nodes);
}

namespace {

// One row of the linear system for the gate iterate (n, m, h) (SPEC.md §1.2):
//   diag = C/dt + 2 kappa/dx^2 + p,  rhs = C/dt V^j + q,
//   p = g_Na m^3 h + g_K n^4 + g_L,  q = g_Na m^3 h E_Na + g_K n^4 E_K + g_L E_L.
// Parameters by value: the loops below must not reload them through a
// reference that could alias the output arrays.
struct RowParams {
    double g_Na, g_K, g_L, E_Na, E_K, E_L;
};

inline void assemble_row(const RowParams& p, double c_dt, double two_k, double V_old, double n, double m,
                         double h, double& diag, double& rhs) {
    const double gna = p.g_Na * m * m * m * h;
    const double n2 = n * n;
    const double gk = p.g_K * n2 * n2;
    diag = c_dt + two_k + gna + gk + p.g_L;
    rhs = c_dt * V_old + gna * p.E_Na + gk * p.E_K + p.g_L * p.E_L;
}

// Backward-Euler gates at the iterate V (eqs 4.28-4.29, from the old gates
// y^j) and the next iteration's row, for one node: the reference path.
inline void update_node_exact(const RowParams& p, double dt, double c_dt, double two_k, double V_old, double V,
                              double n_old, double m_old, double h_old, double& n_new, double& m_new,
                              double& h_new, double& diag, double& rhs) {
    const GateRates r = gate_rates(V);
    const double n = gate_backward_euler(n_old, dt, r.alpha_n, r.beta_n);
    const double m = gate_backward_euler(m_old, dt, r.alpha_m, r.beta_m);
    const double h = gate_backward_euler(h_old, dt, r.alpha_h, r.beta_h);
    n_new = n;
    m_new = m;
    h_new = h;
    assemble_row(p, c_dt, two_k, V_old, n, m, h, diag, rhs);
}

// The rates for |V| <= kTaylorRange away from V = 10 and 25
// (needs_exact_rates false), written to vectorize: b from exp_taylor (no libm
// call) and the plain quotients x/(e^x - 1) (no branch).
inline GateRates rates_fast(double V) {
    const double b = exp_taylor(-V / 720.0);
    const double b2 = b * b, b4 = b2 * b2, b8 = b4 * b4, b16 = b8 * b8, b32 = b16 * b16;
    const double e80 = b8 * b, e18 = b32 * b8, e20 = b32 * b4, e10 = e20 * e20;
    GateRates r;
    r.alpha_n = 0.1 * ((10.0 - V) / 10.0) / (kE1 * e10 - 1.0);
    r.alpha_m = ((25.0 - V) / 10.0) / (kE25 * e10 - 1.0);
    r.beta_h = 1.0 / (kE3 * e10 + 1.0);
    r.beta_n = 0.125 * e80;
    r.beta_m = 4.0 * e18;
    r.alpha_h = 0.07 * e20;
    return r;
}

// update_node_exact with rates_fast. A node whose result is not finite
// anyway (an extreme dt) is redone on the exact path.
inline void update_node_fast(const RowParams& p, double dt, double c_dt, double two_k, double V_old, double V,
                             double n_old, double m_old, double h_old, double& n_new, double& m_new,
                             double& h_new, double& diag, double& rhs) {
    const GateRates r = rates_fast(V);
    const double n = gate_backward_euler(n_old, dt, r.alpha_n, r.beta_n);
    const double m = gate_backward_euler(m_old, dt, r.alpha_m, r.beta_m);
    const double h = gate_backward_euler(h_old, dt, r.alpha_h, r.beta_h);
    n_new = n;
    m_new = m;
    h_new = h;
    assemble_row(p, c_dt, two_k, V_old, n, m, h, diag, rhs);
}

// All nodes: the vectorized pass, then the exact path where it is needed.
// noinline keeps the restrict contract of the arguments, which the
// vectorizer needs, from dissolving into the caller.
__attribute__((noinline)) MYOSCALE_SIMD_CLONES void update_gates_and_assemble(
    const RowParams prm, double dt, double c_dt, double two_k, Index N, const double* __restrict__ V_old,
    const double* __restrict__ V, const double* __restrict__ n_old, const double* __restrict__ m_old,
    const double* __restrict__ h_old, double* __restrict__ n_new, double* __restrict__ m_new,
    double* __restrict__ h_new, double* __restrict__ diag, double* __restrict__ rhs) {
    const RowParams p = prm;  // a local copy the compiler keeps in registers
    for (Index i = 0; i < N; ++i)
        update_node_fast(p, dt, c_dt, two_k, V_old[i], V[i], n_old[i], m_old[i], h_old[i], n_new[i], m_new[i],
                         h_new[i], diag[i], rhs[i]);
    for (Index i = 0; i < N; ++i)
        if (needs_exact_rates(V[i]) || !std::isfinite(n_new[i] + m_new[i] + h_new[i]))
            update_node_exact(p, dt, c_dt, two_k, V_old[i], V[i], n_old[i], m_old[i], h_old[i], n_new[i],
                              m_new[i], h_new[i], diag[i], rhs[i]);
}

[[noreturn]] void throw_non_finite(const double* V, Index N, long step_index, double dx, double dt) {
    Index i = 0;
    while (i < N && std::isfinite(V[i])) ++i;
    throw NumericalError("Hodgkin-Huxley cable: V turned non-finite (" + format_number(i < N ? V[i] : NAN) +
                         ") at step " + std::to_string(step_index) + " (t = " + format_number(step_index * dt) +
                         " ms), node " + std::to_string(i) + " (x = " + format_number(i * dx) + " cm)");
}

// --- Crank-Nicolson (Hines' staggered scheme; see the header) -------------------

// exp(z) for |z| <= kExpRange without a libm call (so the gate pass
// vectorizes): exp_taylor(z/32)^32, five squarings of a Taylor value
// accurate to rounding; relative error ~32 ulp (< 1e-14).
constexpr double kExpRange = 8.0;
inline double exp_small(double z) {
    double e = exp_taylor(z * (1.0 / 32.0));
    e *= e;
    e *= e;
    e *= e;
    e *= e;
    return e * e;
}

/// Exact gate update over dt with frozen rates, given e = exp(-dt (alpha + beta)).
inline double gate_exponential(double y_old, double alpha, double sigma, double e) {
    const double y_inf = alpha / sigma;
    return y_inf + (y_old - y_inf) * e;
}

inline double max3(double a, double b, double c) { return std::max(a, std::max(b, c)); }

// The rates at V^{j+1} and the gates y^{j+3/2} from y^{j+1/2}, reference path.
inline void cn_gates_exact(double dt, double V, double n_old, double m_old, double h_old, double& n_new,
                           double& m_new, double& h_new) {
    const GateRates r = gate_rates(V);
    const double sn = r.alpha_n + r.beta_n, sm = r.alpha_m + r.beta_m, sh = r.alpha_h + r.beta_h;
    n_new = gate_exponential(n_old, r.alpha_n, sn, std::exp(-dt * sn));
    m_new = gate_exponential(m_old, r.alpha_m, sm, std::exp(-dt * sm));
    h_new = gate_exponential(h_old, r.alpha_h, sh, std::exp(-dt * sh));
}

// The same written to vectorize (rates_fast, exp_small); `arg` receives the
// largest dt (alpha + beta) of the node, which must be <= kExpRange for exp_small.
inline void cn_gates_fast(double dt, double V, double n_old, double m_old, double h_old, double& n_new,
                          double& m_new, double& h_new, double& arg) {
    const GateRates r = rates_fast(V);
    const double sn = r.alpha_n + r.beta_n, sm = r.alpha_m + r.beta_m, sh = r.alpha_h + r.beta_h;
    arg = dt * max3(sn, sm, sh);
    n_new = gate_exponential(n_old, r.alpha_n, sn, exp_small(-dt * sn));
    m_new = gate_exponential(m_old, r.alpha_m, sm, exp_small(-dt * sm));
    h_new = gate_exponential(h_old, r.alpha_h, sh, exp_small(-dt * sh));
}

__attribute__((noinline)) MYOSCALE_SIMD_CLONES void cn_update_gates(
    double dt, Index N, const double* __restrict__ V, const double* __restrict__ n_old,
    const double* __restrict__ m_old, const double* __restrict__ h_old, double* __restrict__ n_new,
    double* __restrict__ m_new, double* __restrict__ h_new, double* __restrict__ arg) {
    for (Index i = 0; i < N; ++i)
        cn_gates_fast(dt, V[i], n_old[i], m_old[i], h_old[i], n_new[i], m_new[i], h_new[i], arg[i]);
    for (Index i = 0; i < N; ++i)
        if (needs_exact_rates(V[i]) || !(arg[i] <= kExpRange))
            cn_gates_exact(dt, V[i], n_old[i], m_old[i], h_old[i], n_new[i], m_new[i], h_new[i]);
}

/// Check the state, size the workspace and set the off-diagonals -kappa/dx^2
/// (doubled at the ends by the ghost nodes) of one step; returns kappa/dx^2.
double prepare_step(const char* what, const HhCableState& s, const HhParameters& p, double dx, StepWorkspace& w) {
    const Index N = s.V.size();
    if (N < 2) throw InputError(std::string(what) + ": the cable needs at least 2 nodes, got " + std::to_string(N));
    if (s.n.size() != N || s.m.size() != N || s.h.size() != N)
        throw InputError(std::string(what) + ": V, n, m, h must have the same length (" + std::to_string(N) + ")");
    w.resize(N);
    const double k = cable_kappa(p) / (dx * dx);
    w.sub.setConstant(-k);
    w.sup.setConstant(-k);
    w.sup[0] = -2.0 * k;
    w.sub[N - 1] = -2.0 * k;
    return k;
}

}  // namespace

void advance_gates_exactly(HhCableState& s, double tau) {
    const Index N = s.V.size();
    if (s.n.size() != N || s.m.size() != N || s.h.size() != N)
        throw InputError("advance_gates_exactly: V, n, m, h must have the same length (" + std::to_string(N) + ")");
    for (Index i = 0; i < N; ++i) cn_gates_exact(tau, s.V[i], s.n[i], s.m[i], s.h[i], s.n[i], s.m[i], s.h[i]);
}

void cable_step_cn(HhCableState& s, const HhParameters& p, double dx, double dt, double source_current,
                   StepWorkspace& w, long step_index) {
    const double k = prepare_step("cable_step_cn", s, p, dx, w);
    const Index N = s.V.size();
    const double c2_dt = 2.0 * p.C / dt;  // the half step dt/2 to V^h = (V^j + V^{j+1})/2

    const double* V_old = s.V.data();
    double *diag = w.diag.data(), *rhs = w.rhs.data(), *V_new = w.V_iter.data();
    const RowParams prm{p.g_Na, p.g_K, p.g_L, p.E_Na, p.E_K, p.E_L};
    for (Index i = 0; i < N; ++i)
        assemble_row(prm, c2_dt, 2.0 * k, V_old[i], s.n[i], s.m[i], s.h[i], diag[i], rhs[i]);
    rhs[0] += source_current / (kPi * p.a * dx);
    thomas_solve(N, w.sub.data(), diag, w.sup.data(), rhs, rhs, w.work.data());  // rhs = V^h
    bool finite = true;
    for (Index i = 0; i < N; ++i) {
        V_new[i] = 2.0 * rhs[i] - V_old[i];
        finite = finite && std::isfinite(V_new[i]);
    }
    if (!finite) throw_non_finite(V_new, N, step_index, dx, dt);
    cn_update_gates(dt, N, V_new, s.n.data(), s.m.data(), s.h.data(), w.n_new.data(), w.m_new.data(),
                    w.h_new.data(), w.work.data());
    s.V.swap(w.V_iter);
    s.n.swap(w.n_new);
    s.m.swap(w.m_new);
    s.h.swap(w.h_new);
}

int cable_step(HhCableState& s, const HhParameters& p, double dx, double dt, double source_current,
               const IterationControl& ctl, StepWorkspace& w, long step_index) {
    const double k = prepare_step("cable_step", s, p, dx, w);
    const Index N = s.V.size();
    const double c_dt = p.C / dt;
    // Eq 4.26: the ghost node V_{-1} = V_1 + 2 dx R Is/(pi a^2) with
    // kappa = a/(2R) leaves the source Is/(pi a dx) in uA/cm^2 at node 0.
    const double source = source_current / (kPi * p.a * dx);

    const double* V_old = s.V.data();
    const double *n_old = s.n.data(), *m_old = s.m.data(), *h_old = s.h.data();
    double *diag = w.diag.data(), *rhs = w.rhs.data(), *V_it = w.V_iter.data();
    double *n_new = w.n_new.data(), *m_new = w.m_new.data(), *h_new = w.h_new.data();

    const RowParams prm{p.g_Na, p.g_K, p.g_L, p.E_Na, p.E_K, p.E_L};
    for (Index i = 0; i < N; ++i) {
        assemble_row(prm, c_dt, 2.0 * k, V_old[i], n_old[i], m_old[i], h_old[i], diag[i], rhs[i]);
        V_it[i] = V_old[i];  // V^0 = V^j
    }
    rhs[0] += source;

    double change = 0.0;
    for (int it = 1; it <= ctl.max_iterations; ++it) {
        thomas_solve(N, w.sub.data(), diag, w.sup.data(), rhs, rhs, w.work.data());  // rhs now holds V^{nu+1}
        change = 0.0;
        bool finite = true;
        for (Index i = 0; i < N; ++i) {
            const double V = rhs[i], d = std::abs(V - V_it[i]);
            finite = finite && std::isfinite(V);
            change = d > change ? d : change;
            V_it[i] = V;
        }
        if (!finite) throw_non_finite(V_it, N, step_index, dx, dt);
        // Gate update at V^{nu+1} from the old gates y^j (eqs 4.28-4.29) and
        // the next iteration's system, in array passes that vectorize.
        update_gates_and_assemble(prm, dt, c_dt, 2.0 * k, N, V_old, V_it, n_old, m_old, h_old, n_new, m_new, h_new,
                                  diag, rhs);
        rhs[0] += source;
        if (change < ctl.tol) {
            s.V.swap(w.V_iter);
            s.n.swap(w.n_new);
            s.m.swap(w.m_new);
            s.h.swap(w.h_new);
            return it;
        }
    }
    throw SolverError("Hodgkin-Huxley fixed-point iteration did not converge at step " + std::to_string(step_index) +
                      " (t = " + format_number(step_index * dt) + " ms): ||dV||_inf = " + format_number(change) +
                      " mV after " + std::to_string(ctl.max_iterations) + " iterations (tol " +
                      format_number(ctl.tol) + " mV); reduce dt or raise max_iterations");
}

}  // namespace myoscale::excitation
