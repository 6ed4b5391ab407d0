// Hodgkin-Huxley cable (SPEC.md §1.2, dissertation §4.2, eqs 4.13-4.30).
//
// Units (SPEC.md §0): V in mV (rest = 0, depolarisation positive), t in ms,
// x in cm, C in uF/cm^2, g in mS/cm^2, membrane currents in uA/cm^2, the
// injected stimulus Is in uA, fibre radius a in cm, axial resistance R as
// printed ("ohm cm", see cable_unit_factor).
//
//   C dV/dt = kappa V_xx - I_ion,                       kappa = u a / (2 R)
//   I_ion   = g_Na m^3 h (V - E_Na) + g_K n^4 (V - E_K) + g_L (V - E_L)
//   dy/dt   = alpha_y(V) (1 - y) - beta_y(V) y,          y in {n, m, h}
//
// Scheme (eqs 4.20-4.29): backward Euler in time, central differences in
// space, a Thomas solve for V per fixed-point (Mascagni) iteration on the
// gates, until ||V^{nu+1} - V^nu||_inf < tol. Node 0 carries the injected
// current through the ghost node V_{-1} = V_1 + 2 dx R Is/(pi a^2), which
// turns into the source Is/(pi a dx) in uA/cm^2 (R cancels against kappa);
// node M has the zero-flux ghost V_{M+1} = V_{M-1}.
//
// Extension (issue #14, not in the dissertation): a second-order scheme,
// HhScheme::CrankNicolson, Hines' staggered method as NEURON's secondorder
// option uses it (Hines 1984, Int J Biomed Comput 15:69). The gates live at
// the half steps t_{j+1/2}; V at the time levels t_j.
//   * V: with the gates y^{j+1/2} frozen, I_ion = p V - q is linear in V, so
//     Crank-Nicolson needs no iteration: one tridiagonal solve per step,
//       (2C/dt + 2kappa/dx^2 + p) V^h - (kappa/dx^2)(V^h_{m-1} + V^h_{m+1})
//           = (2C/dt) V^j + q (+ Is/(pi a dx) at node 0),
//     V^{j+1} = 2 V^h - V^j  (V^h = (V^j + V^{j+1})/2: the same rows as the
//     backward-Euler ones with C/dt -> 2C/dt, so the same boundary rows).
//   * Gates: the exact solution of dy/dt = alpha (1 - y) - beta y with the
//     rates frozen at V^{j+1}, the midpoint of [t_{j+1/2}, t_{j+3/2}]:
//       y^{j+3/2} = y_inf + (y^{j+1/2} - y_inf) exp(-dt (alpha + beta)),
//     y_inf = alpha/(alpha + beta). Exact exponentials keep every gate in
//     [0, 1] for any dt (the trapezoidal gate rule would not).
// Both halves are midpoint rules on the staggered grid, so the scheme is
// second order in dt (measured: tests/python/test_hodgkin_huxley_cn.py); it
// is unconditionally stable for the linear part (CN is A-stable), though not
// L-stable: the shortest cable mode is multiplied by (1 - z/2)/(1 + z/2),
// z = 4 kappa dt/(C dx^2), per step (-0.59 at dx = 0.01 cm, dt = 0.02 ms), so
// sharp data ring while they decay; the §1.2 runs converge at second order.
// The start: y^{1/2} = y^0 advanced by dt/2 at V^0; the end: the gates are
// brought back to t_N by the exact half step backwards (rates at V^N), so
// final_state is synchronous as for backward Euler. The stimulus of step j
// (on for j < round(Ts/dt), SPEC.md §0) enters as its mean over the step,
// which is exact when Ts is a multiple of dt.
#pragma once

#include <cstdint>
#include <vector>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/progress.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::excitation {

/// Membrane and cable parameters, SPEC.md §1.2 table (dissertation §4.2).
struct HhParameters {
    double C = 1.0;       ///< membrane capacitance, uF/cm^2
    double E_Na = 115.0;  ///< sodium reversal potential, mV (rest = 0)
    double E_K = -12.0;   ///< potassium reversal potential, mV
    /// Leak reversal potential, mV, as printed in §4.2. The value giving zero
    /// resting current is 10.5989 (two digits transposed in print); the printed
    /// value leaves 2.7e-3 uA/cm^2 at rest (SPEC.md §1.2).
    double E_L = 10.5898;
    double g_Na = 120.0;  ///< maximal sodium conductance, mS/cm^2
    double g_K = 36.0;    ///< maximal potassium conductance, mS/cm^2
    double g_L = 0.3;     ///< leak conductance, mS/cm^2
    double a = 0.2;       ///< fibre radius, cm
    double R = 10.2;      ///< specific axial resistance as printed ("ohm cm")
    /// Unit factor u in kappa = u a/(2R) (SPEC.md §1.2 [A]). u = 1 reads R as
    /// kOhm cm (kappa = 0.0098 mS: a travelling wave, the dissertation's
    /// Figs 4-9/4-10); u = 1000 reads R literally in Ohm cm, the classic
    /// squid-axon reading (kappa = 9.8 mS: the stimulus stays sub-threshold).
    double cable_unit_factor = 1.0;
};

/// The leak reversal potential with zero resting current (SPEC.md §1.2).
constexpr double kZeroRestE_L = 10.5989;

/// The table of the HH parameters (unit, default = the §1.2 table as printed,
/// range, source) and its named sets "printed" (the defaults, HH-1),
/// "literal_ohm_cm" (u = 1000, HH-2) and "zero_rest_current" (E_L = 10.5989).
const StructTable<HhParameters>& hh_parameter_table();

/// Range-check every parameter against the table (C, a, R, u > 0; g >= 0; all finite).
void validate(const HhParameters& p);

/// Axial coupling kappa = u a/(2R), in mS (SPEC.md §1.2 "Units").
double cable_kappa(const HhParameters& p);

// --- rate functions (SPEC.md §1.2, classic HH 1952, shifted convention) ------
// V in mV, rates in 1/ms. alpha_n and alpha_m have removable singularities at
// V = 10 and V = 25; they are evaluated through x/(e^x - 1) with its Taylor
// series near x = 0, so the limits 0.1 and 1.0 come out continuously.

/// x / (exp(x) - 1), equal to 1 at x = 0, accurate for all finite x.
double exprel_inverse(double x);

double alpha_n(double V);
double beta_n(double V);
double alpha_m(double V);
double beta_m(double V);
double alpha_h(double V);
double beta_h(double V);

/// All six rates at one voltage.
struct GateRates {
    double alpha_n, beta_n, alpha_m, beta_m, alpha_h, beta_h;
};
/// Fused evaluation from one exponential, b = exp(-V/720), whose powers give
/// all six (the form the cable's vectorized pass uses, see the .cpp). Agrees
/// with gate_rates_reference to ~1e-13 relative.
GateRates gate_rates(double V);
/// One call of each rate function above (the readable reference).
GateRates gate_rates_reference(double V);

/// Gating variables of one node.
struct Gates {
    double n, m, h;
};

/// Equilibrium y_eq = alpha_y/(alpha_y + beta_y) at V (eq 4.30).
Gates gate_equilibrium(double V);

/// I_ion at one node, uA/cm^2 (SPEC.md §1.2).
double ionic_current(const HhParameters& p, double V, const Gates& g);

/// Backward-Euler gate update (eqs 4.28-4.29):
///   y^{j+1} = (y^j + dt alpha) / (1 + dt (alpha + beta)), rates at V^{j+1}.
inline double gate_backward_euler(double y_old, double dt, double alpha, double beta) {
    return (y_old + dt * alpha) / (1.0 + dt * (alpha + beta));
}

// --- the cable -------------------------------------------------------------------

/// State of the cable on nodes x_m = m dx, m = 0..M.
struct HhCableState {
    VectorXd V, n, m, h;
};

/// Resting state of SPEC.md §1.2: V = 0, gates at their equilibria at V = 0.
HhCableState resting_state(Index nodes);

/// Scratch space for one backward-Euler step (reused across steps, no
/// allocation inside the time loop).
struct StepWorkspace {
    VectorXd sub, sup, diag, rhs, V_iter, work, n_new, m_new, h_new;
    void resize(Index nodes);
};

/// Settings of the fixed-point iteration.
struct IterationControl {
    double tol = 1e-8;        ///< on ||V^{nu+1} - V^nu||_inf, mV
    int max_iterations = 100; ///< linear solves per step before SolverError
};

/// One backward-Euler step of the cable (SPEC.md §1.2 "Scheme"): advances
/// `state` from t_j to t_j + dt. `source_current` is Is(t_j) in uA (SPEC.md §0:
/// the source is evaluated at t_j also in this implicit step). The iterate
/// V^0 is V^j. Returns the number of linear solves. Throws SolverError (naming
/// `step_index`) if the iteration does not reach tol within max_iterations,
/// NumericalError (naming step and node) if V turns non-finite.
int cable_step(HhCableState& state, const HhParameters& p, double dx, double dt,
               double source_current, const IterationControl& ctl, StepWorkspace& w, long step_index = 0);

/// Exact-exponential gate update over `tau` (ms; negative: backwards) with
/// the rates frozen at the node's current V: y <- y_inf + (y - y_inf) e^{-tau (alpha + beta)}.
/// The half steps of the Crank-Nicolson scheme (start and end of a run).
void advance_gates_exactly(HhCableState& state, double tau);

/// One Crank-Nicolson step of Hines' staggered scheme (see the top of this
/// file): on entry V = V^j and the gates at t_{j+1/2}; on exit V = V^{j+1}
/// and the gates at t_{j+3/2}. `source_current` is Is of step j, uA. One
/// tridiagonal solve, no iteration. NumericalError (naming step and node) if
/// V turns non-finite.
void cable_step_cn(HhCableState& state, const HhParameters& p, double dx, double dt, double source_current,
                   StepWorkspace& w, long step_index = 0);

/// Time scheme of a cable run.
enum class HhScheme {
    BackwardEuler,  ///< SPEC.md §1.2: backward Euler + Mascagni fixed point (first order; HH-1)
    CrankNicolson,  ///< extension: Hines' staggered Crank-Nicolson (second order; see the top of this file)
};

/// Largest |Is| accepted, uA: 100 times HH-1's 10 uA. At the HH-1 grid
/// (a = 0.2 cm, dx = 0.01 cm) it injects Is/(pi a dx) = 1.6e5 uA/cm^2, which
/// charges the membrane by 1.6e5 mV/ms: ~1 V across it within 10 us, past
/// electrical breakdown of a real membrane, where the model has no meaning.
constexpr double kMaxHhStimulus = 1000.0;

/// A run of the cable from the resting state (SPEC.md §1.2, HH-1/HH-2).
struct HhCableOptions {
    double length = 3.0;               ///< cable length L, cm; a multiple of dx
    double dx = 0.01;                  ///< cm
    double dt = 0.01;                  ///< ms
    double t_end = 12.0;               ///< ms; N = round(t_end/dt) steps
    double stimulus_current = 10.0;    ///< Is, uA, |Is| <= kMaxHhStimulus
    double stimulus_duration = 0.2;    ///< Ts, ms: on for steps n < round(Ts/dt)
    HhScheme scheme = HhScheme::BackwardEuler;
    IterationControl iteration;         ///< backward Euler only (Crank-Nicolson does not iterate)
    std::vector<double> probe_x;        ///< history of V at the nearest nodes
    std::vector<double> snapshot_times; ///< V over the cable at the nearest time levels
    std::vector<double> arrival_x;      ///< first V >= arrival_level at the nearest nodes
    double arrival_level = 50.0;        ///< mV
};

struct HhCableResult {
    VectorXd x;                        ///< node positions (M+1)
    VectorXd t;                        ///< time levels 0..N actually computed
    std::vector<Index> probe_nodes;
    RowMatrixXd probe_V;               ///< (levels x probes)
    std::vector<Index> snapshot_steps; ///< time level of each snapshot
    RowMatrixXd snapshots;             ///< (snapshots x nodes); rows of unreached levels are NaN
    std::vector<Index> arrival_nodes;
    VectorXd arrival_times;            ///< linearly interpolated; NaN where V never reached the level
    VectorXd peak_per_node;            ///< max over the run of V at each node
    double peak_V = 0.0;               ///< max over cable and run
    std::vector<std::int32_t> iterations; ///< linear solves per step (1 for Crank-Nicolson)
    long steps_requested = 0;
    long steps_done = 0;               ///< < steps_requested only if progress or an interrupt stopped the run
    bool interrupted = false;          ///< stopped by an interrupt request (Ctrl-C)
    HhCableState final_state;
};

/// Node index of position x on a grid of spacing dx over [0, L] (nearest
/// node); throws InputError if x lies outside [0, L].
Index nearest_node(double x, double dx, double length, const char* what);

/// Check every option (InputError naming the option).
void validate(const HhCableOptions& o);

/// Bytes a run allocates (state and workspace per node, time levels,
/// iteration counts, probe histories, snapshots).
double cable_memory_bytes(const HhCableOptions& o);

/// Run the cable; validates every option (InputError naming the option),
/// refuses runs above the memory budget (MemoryBudgetError). `progress` is
/// called every 256 steps (false stops the run); an interrupt request stops it
/// at the last complete step with interrupted = true.
HhCableResult solve_cable(const HhParameters& p, const HhCableOptions& opt, const ProgressFn& progress = nullptr);

}  // namespace myoscale::excitation
