// FitzHugh-Nagumo excitation in 1D (SPEC.md §1.3; the kernels are shaped so
// that the branched-tree solver of §1.4 can reuse them).
//
//   dV/dt = c1 V_xx + f(V, W) + Is,   f(V, W) = c2 V - c3 V^3/3 + c4 W      (§1.3 [R])
//   dW/dt = g(V, W) = -(V - a + b W)/c5,  a = 0.7, b = 0.8
//
// V and W are dimensionless; t and x are in model units (§0). A negative Is
// excites: rest is V ~ +1.2, the excited state V ~ -2 (FitzHugh's 1961 signs).
//
// Grid: nodes m = 0..M at x_m = m dx; zero flux by Neumann ghosts
// V_{-1} = V_1, V_{M+1} = V_{M-1} (§0), i.e. the Laplacian Lap_N has rows
// (1, -2, 1)/dx^2, first row (-2, 2)/dx^2 and last row (2, -2)/dx^2 (§1.3).
// Step counts are N = step_count(T, dt) = round(T/dt), t_n = n dt; the stimulus
// is on for the steps n < round(Ts/dt) and evaluated at t_n, also in implicit
// steps (§0).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/progress.hpp"
#include "myoscale/core/tridiagonal.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::excitation {

// ---------------------------------------------------------------- parameters

/// c1..c5, a, b of §1.3; all dimensionless (model units).
struct FhnParameters {
    double c1 = 1.0;   ///< diffusion coefficient (length^2/time)
    double c2 = 1.0;   ///< linear reaction coefficient (1/time)
    double c3 = 1.0;   ///< cubic reaction coefficient (1/time)
    double c4 = 1.0;   ///< V-W coupling (1/time)
    double c5 = 12.5;  ///< recovery time scale (time)
    double a = 0.7;
    double b = 0.8;
};

/// The table of the FHN parameters (unit, default = set S1, range, source)
/// and its named sets "S1" (§4.3/4.4 cable, §8.1 tree), "S2" (§4.4 phase
/// plane, FitzHugh's BVP c = 3), "S3" (§8.5, S1 sped up tenfold).
const StructTable<FhnParameters>& fhn_parameter_table();

/// A named set; InputError listing the sets otherwise.
FhnParameters fhn_parameter_set(const std::string& name);

/// Range-check every parameter against the table (c1 >= 0, c3 > 0, c5 > 0, all finite).
void validate(const FhnParameters& p);

/// Reaction term f(V, W) (§1.3 [R]).
inline double fhn_reaction(const FhnParameters& p, double v, double w) {
    return p.c2 * v - p.c3 * v * v * v / 3.0 + p.c4 * w;
}
/// df/dV = c2 - c3 V^2 (the frozen-W reaction derivative used by the bounds).
inline double fhn_reaction_dv(const FhnParameters& p, double v) { return p.c2 - p.c3 * v * v; }
/// Recovery rate g(V, W) = -(V - a + b W)/c5.
inline double fhn_recovery(const FhnParameters& p, double v, double w) {
    return -(v - p.a + p.b * w) / p.c5;
}

// ------------------------------------------------------ rest state and roots

struct FhnState {
    double v;
    double w;
};

/// Real roots of c3 x^3 + c2 x^2 + c1 x + c0 = 0, ascending (1 or 3 entries;
/// a double root is listed twice). Trigonometric/Cardano start, Newton polish.
std::vector<double> real_cubic_roots(double k3, double k2, double k1, double k0);

/// Rest state: f(V, W) = 0 and g(V, W) = 0, i.e. W = (a - V)/b and
/// -c3 V^3/3 + (c2 - c4/b) V + c4 a/b = 0. InputError if the root is not unique.
FhnState rest_state(const FhnParameters& p);

/// Roots V1 < V2 < V3 of the frozen reaction f(V, w_frozen) = 0 (eq 4.33).
/// InputError unless there are three distinct real roots.
std::array<double, 3> frozen_roots(const FhnParameters& p, double w_frozen);

/// Travelling-front speed of the frozen (bistable) problem, eq 4.34:
/// c = sqrt(c1 c3 / 6) |V1 + V3 - 2 V2| (length/time).
double front_speed_frozen(const FhnParameters& p, double w_frozen);

// ------------------------------------------------------------ stability bounds

/// Heat-equation (naive) FTCS bound dt = dx^2 / (2 c1) (§1.3 (a)).
double heat_equation_dt(double c1, double dx);

/// max |f'(V)| = max |c2 - c3 V^2| over V in [v_lo, v_hi] (exact: the extremes
/// are at the ends and at V = 0).
double max_abs_reaction_derivative(const FhnParameters& p, double v_lo, double v_hi);

/// Refined FTCS bound (eq 4.44): all eigenvalues of I + dt(c1 Lap_N + diag f')
/// >= -1 gives dt <= 2 / (4 c1/dx^2 + max|f'|). Using max|f'| (not only the
/// most negative f') is conservative when f' > 0 dominates. c1 >= 0; +inf if
/// c1 = 0 and max|f'| = 0.
double ftcs_stability_bound(double c1, double dx, double max_abs_fprime);

/// Minimum eigenvalue of a symmetric tridiagonal matrix (diag d, off-diagonal e,
/// e.size() = d.size() - 1) by Sturm-sequence bisection to ~1e-14 relative.
double symmetric_tridiagonal_min_eigenvalue(const std::vector<double>& d, const std::vector<double>& e);

/// Minimum eigenvalue of the BTCS "inverse amplification" matrix
/// I - dt c1 Lap_N - dt diag(fprime) (§1.3 (b), FHN-EIG). Lap_N is not
/// symmetric (end rows (-2, 2)); the diagonal similarity S = diag(sqrt 2, 1,
/// ..., 1, sqrt 2) makes it symmetric with the same spectrum.
double btcs_min_eigenvalue(double c1, double dx, double dt, const double* fprime, Index n_nodes);

// ------------------------------------------------------------- tridiagonal

/// The factors of the constant matrix I - mu Lap_N (mu = c1 dt/dx^2; the PC
/// corrector's matrix: diagonal 1 + 2 mu, off-diagonals -mu, end rows
/// (1 + 2 mu, -2 mu)), computed once per run so each corrector solve is two
/// sweeps (core/tridiagonal.hpp).
TridiagonalFactor neumann_heat_factor(Index n_nodes, double mu);

// --------------------------------------------------------------- kernels

/// One fused FTCS pass (eq 4.36) over a line of n >= 2 nodes with Neumann
/// ghosts at both ends:
///   Vout_m = V_m + dt (mu_dt Lap_m + f(V_m, W_m) + src_m)  with mu_dt = c1/dx^2,
///   Wout_m = W_m + dt g(V_m, W_m)  (forward Euler), unless w_frozen is set
///   (then W is not read or written: pass nullptr and f uses *w_frozen).
/// The source adds `source` to the nodal equation of node `source_node` (< 0: none).
/// Returns the index of the first node whose new V is non-finite, or -1.
Index fhn_ftcs_step(const FhnParameters& p, double dt, double dx, const double* v, const double* w,
                    double* v_out, double* w_out, Index n, const double* w_frozen,
                    Index source_node, double source);

/// The same fused FTCS update for the nodes [begin, end) only, from their
/// neighbours m - 1 and m + 1 (which must exist in v: begin >= 1, and node
/// `end` must be readable). End and junction nodes are left to the caller, so
/// branch interiors of the §1.4 tree reuse this kernel. Returns the first
/// non-finite node in [begin, end) or -1.
Index fhn_ftcs_interior(const FhnParameters& p, double dt, double dx, const double* v, const double* w,
                        double* v_out, double* w_out, Index begin, Index end, const double* w_frozen);

/// Settings of the implicit steps.
struct ImplicitSettings {
    double tol = 1e-10;       ///< ||dV||_inf (and ||dW||_inf) below which the iteration stops
    int max_iterations = 50;  ///< SolverError when exceeded
};

/// Predictor-corrector step (§1.3 (b), eqs 4.45-4.48) in place on v (and w):
/// FTCS predictor, then (I - dt c1 Lap_N) V^(k+1) = V^n + dt (f(V^(k), W^(k)) + src),
/// W^(k+1) = W^n + dt g(V^(k), W^(k)) (w active) until the update is below tol.
/// Returns the number of corrector iterations; SolverError if it does not converge
/// (or the iterate turns non-finite). `work` must hold >= 4 n doubles.
int fhn_pc_step(const FhnParameters& p, double dt, double dx, const TridiagonalFactor& heat, double* v,
                double* w, Index n, const double* w_frozen, Index source_node, double source,
                const ImplicitSettings& s, double* work);

/// BTCS + Newton step (§1.3 (c), eqs 4.49-4.53) in place: solve
/// R(V) = V - V^n - dt (c1 Lap_N V + f(V, W^n) + src) = 0 by Newton with the
/// tridiagonal Jacobian I - dt c1 Lap_N - dt diag f'(V); then W by backward
/// Euler W^{n+1} = (W^n - dt (V^{n+1} - a)/c5) / (1 + dt b/c5) (w active).
/// Returns the Newton iterations; SolverError beyond max_iterations.
/// `work` must hold >= 6 n doubles.
int fhn_btcs_newton_step(const FhnParameters& p, double dt, double dx, double* v, double* w, Index n,
                         const double* w_frozen, Index source_node, double source,
                         const ImplicitSettings& s, double* work);

// ---------------------------------------------------------------- cable run

enum class CableScheme { Ftcs, PredictorCorrector, BtcsNewton };

/// How the stimulus current enters at node 0 (§1.3 "Stimulated cable").
enum class StimulusMode {
    EndNode,    ///< [A] default: Is added to node 0's equation, dV0/dt = c1(2V1-2V0)/h^2 + f + Is
    NodeSource  ///< rejected alternative: ghost flux dV/dx(0) = -Is, i.e. a source 2 c1 Is/h at node 0
};

/// Largest |Is| accepted (model units). Is enters as dt Is per step at node 0;
/// the excited state is V ~ -2 and the demo's strong stimulus is |Is| = 800,
/// so 1e6 leaves three orders of magnitude of headroom while refusing inputs
/// that only overflow (1e300 gives V ~ 1e298 after one step).
constexpr double kMaxFhnStimulus = 1e6;

struct CableOptions {
    CableScheme scheme = CableScheme::Ftcs;
    double dx = 0.1;
    double dt = 0.001;
    double t_end = 0.0;                ///< N = step_count(t_end, dt) steps
    bool frozen_w = false;             ///< W == w_frozen (eq 4.33), no W equation
    double w_frozen = 0.0;
    double stimulus_current = 0.0;     ///< Is, |Is| <= kMaxFhnStimulus
    double stimulus_duration = 0.0;    ///< Ts: on for the steps n < step_count(Ts, dt)
    StimulusMode stimulus_mode = StimulusMode::EndNode;
    ImplicitSettings implicit;         ///< PC / BTCS iteration settings
    bool allow_unstable = false;       ///< FTCS above its bound: run, stop at divergence
    double bound_v_lo = -2.0;          ///< V range over which max|f'| is taken for
    double bound_v_hi = 1.2;           ///< the FTCS bound (§1.3 (a))
    std::vector<double> snapshot_times; ///< record V, W at the steps step_count(t, dt) (in [0, t_end])
    std::vector<Index> probe_nodes;     ///< record V, W at these nodes after every step
};

struct CableResult {
    Index n_steps = 0;                  ///< N = step_count(t_end, dt)
    Index stimulus_steps = 0;           ///< step_count(stimulus_duration, dt)
    std::vector<Index> snapshot_steps;  ///< steps actually recorded (a prefix if the run stopped early)
    RowMatrixXd snapshots_v;            ///< (n_recorded_snapshots x n_nodes)
    RowMatrixXd snapshots_w;
    RowMatrixXd probe_v;                ///< (steps_done + 1 x n_probes), row n = t_n
    RowMatrixXd probe_w;
    std::vector<int> iterations;        ///< per step (0 for FTCS)
    Index steps_done = 0;               ///< steps completed with a finite state
    Index diverged_at_step = -1;        ///< step n whose result was non-finite (allow_unstable), else -1
    bool interrupted = false;           ///< stopped by an interrupt request (Ctrl-C)
    VectorXd v_final, w_final;          ///< last complete finite state
};

/// Check the options for a cable of n_nodes (InputError; StabilityError for
/// FTCS above the refined bound unless allow_unstable).
void validate(const FhnParameters& p, const CableOptions& o, Index n_nodes);

/// Bytes a run of solve_cable allocates (state, probe histories, snapshots,
/// per-step iteration counts) for n_nodes nodes.
double cable_memory_bytes(const CableOptions& o, Index n_nodes);

/// Run the cable from (v0, w0) (w0 ignored with frozen_w). A non-finite state
/// raises NumericalError naming the step and node, unless allow_unstable is
/// set: then the run stops and reports diverged_at_step. `progress` is called
/// every 256 steps (false stops the run: steps_done < n_steps); an interrupt
/// request (Ctrl-C) stops it too and returns the last complete state with
/// interrupted = true.
/// MemoryBudgetError before allocating more than the budget.
CableResult solve_cable(const FhnParameters& p, const CableOptions& o, const VectorXd& v0,
                        const VectorXd& w0, const ProgressFn& progress = nullptr);

/// Outcome of fhn_ftcs_advance.
struct FtcsAdvance {
    Index steps_done = 0;     ///< complete steps now in v (and w)
    Index bad_node = -1;      ///< first node whose V turned non-finite in step steps_done + 1, else -1
    bool interrupted = false; ///< stopped by an interrupt request
};

/// The benchmark kernel: n_steps fused FTCS steps (fhn_ftcs_step, no
/// stimulus) in place on v (and w unless w_frozen), ping-ponging with the
/// scratch buffers scratch_v (and scratch_w) of n doubles each. Stops at the
/// first non-finite V (v, w keep the last finite state) or on an interrupt
/// request (polled every step; v, w hold the last complete step).
FtcsAdvance fhn_ftcs_advance(const FhnParameters& p, double dt, double dx, double* v, double* w, Index n,
                             Index n_steps, const double* w_frozen, double* scratch_v, double* scratch_w);

/// Rightmost upward crossing of `level` over x_m = m dx, linearly interpolated
/// (§1.3 "Front position"); NaN if there is none. Uses core/crossings.
double front_position(const double* v, Index n, double dx, double level = 0.0);

// ------------------------------------------------------- reaction only (§4.4)

struct OdeSettings {
    double rtol = 1e-9;
    double atol = 1e-12;
    double max_step = 0.01;  ///< SPEC §1.3: dt <= 0.01
    double first_step = 1e-3;
    long max_steps = 10'000'000;
};

struct ReactionTrajectory {
    std::vector<double> t, v, w;  ///< accepted steps, t[0] = 0
    double min_v = 0.0;
    long rejected = 0;
    bool interrupted = false;     ///< stopped early by an interrupt request (t.back() < t_end)
};

/// Bytes a reaction-only trajectory to t_end needs at least (t_end/max_step + 1
/// accepted steps of 3 doubles each).
double reaction_memory_bytes(double t_end, const OdeSettings& s);

/// Reaction-only FHN dV/dt = f(V, W), dW/dt = g(V, W) from (v0, w0) to t_end by
/// Dormand-Prince 5(4) with the standard step controller h *= 0.9 err^(-1/5) (§1.3 "Reaction-only
/// threshold"). The Dirac stimulus Is delta(t) is the initial shift v0 = V_R + Is.
/// An interrupt request returns the trajectory so far with interrupted = true.
ReactionTrajectory fhn_reaction_only(const FhnParameters& p, double v0, double w0, double t_end,
                                     const OdeSettings& s = {});

/// Smallest initial V in [v_fires, v_silent] that does not fire ("fires" <=>
/// min V(t) < fire_level for t in [0, t_end]), by bisection to `tol`; the
/// caller gives a bracket with v_fires firing and v_silent not (InputError otherwise).
/// An interrupt request throws Interrupted.
double fhn_firing_threshold(const FhnParameters& p, double w0, double v_fires, double v_silent,
                            double t_end, double tol, double fire_level, const OdeSettings& s = {});

}  // namespace myoscale::excitation
