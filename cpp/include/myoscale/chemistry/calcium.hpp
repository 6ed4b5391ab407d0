// Calcium kinetics and activation (SPEC.md §3.1-§3.4; dissertation §3.1.4 eqs
// 3.12-3.14, §8.4 eqs 8.10-8.17).
//
//   d[Ca]/dt = R0 chi(t) (1 - [Ca]/[Ca]*) - V_m [Ca]/(K_m + [Ca])      (§3.1, [R])
//   chi(t)   = sum_i pulse(t - t_i),
//   pulse(t) = H(t) (exp(-t/tau1) - exp(-t/tau2)) / (tau1 - tau2)      (integral 1)
//   alpha    = [Ca]^2 / ([Ca]^2 + mu^2)
//
// Units (§0): [Ca] in umol/mg, t in s. The pipeline passes t_s = s_c * t_ms (§3.4);
// that conversion lives in the Python layer.
//
// The pulse train is carried by two accumulators per node,
//   A(t) = sum_{t_i <= t} exp(-(t - t_i)/tau1),   B(t) = sum_{t_i <= t} exp(-(t - t_i)/tau2),
// so chi = (A - B)/(tau1 - tau2) exactly and each step costs O(1) per node
// whatever the number of past pulses (A, B decay by constant factors per step).
#pragma once

#include <cstdint>

#include "myoscale/core/parameters.hpp"
#include "myoscale/core/progress.hpp"
#include "myoscale/core/types.hpp"

namespace myoscale::chemistry {

/// SPEC.md §3.1 parameters. Defaults: the §8.4 rat set (named set "rat");
/// the table (units, ranges, sets) is calcium_parameter_table().
struct CalciumParameters {
    double tau1 = 0.005;    ///< pulse decay time [s]
    double tau2 = 0.001;    ///< pulse rise time [s]
    double r0 = 0.2;        ///< release per pulse at low [Ca] [umol/mg]
    double ca_star = 0.2;   ///< saturation concentration [Ca]* [umol/mg]
    double vm = 0.047;      ///< maximal uptake rate V_m [umol/mg/s]
    double km = 0.2;        ///< Michaelis constant K_m [umol/mg]
    double ca0 = 0.2;       ///< initial [Ca] [umol/mg], 0 <= ca0 <= ca_star
    double mu = 0.1;        ///< half-activation concentration of alpha [umol/mg]
};

/// The one declaration of the calcium parameters (model "calcium"): units,
/// ranges, sources and the named sets "rat" (§8.4) and "pipeline" (§8.5).
const StructTable<CalciumParameters>& calcium_parameter_table();

/// Range check by the table (one message format), then the relations between
/// parameters the ranges cannot express: tau1 != tau2, ca0 <= ca_star.
void validate(const CalciumParameters& p);

/// The single pulse chi_hat(t) (§3.1); 0 for t <= 0, tested before any
/// exponential (exp(-t/tau2) overflows for t << 0).
double calcium_pulse(double t, double tau1, double tau2);

/// Exact integral of chi_hat over [a, b] (a <= b); the full integral is 1.
double calcium_pulse_integral(double a, double b, double tau1, double tau2);

/// t* = tau1 tau2 ln(tau1/tau2)/(tau1 - tau2), where chi_hat is maximal (§3.1).
double calcium_pulse_peak_time(double tau1, double tau2);

/// max chi_hat = chi_hat(t*) (133.748 for the rat set).
double calcium_pulse_max(double tau1, double tau2);

/// chi(t) = sum_i chi_hat(t - t_i) for one node's arrival times.
double calcium_pulse_train(double t, const double* arrivals, Index n_arrivals, double tau1, double tau2);

/// alpha([Ca]) = [Ca]^2/([Ca]^2 + mu^2) (§3.1).
inline double calcium_activation(double ca, double mu) {
    const double c2 = ca * ca;
    return c2 / (c2 + mu * mu);
}

enum class CalciumScheme {
    ForwardEuler,  ///< §3.2: x += dt [R0 chi(t_n)(1 - x/[Ca]*) - V_m x/(K_m + x)]
    ExactRelease,  ///< §3.3 CA-1b: release solved exactly over the step, then FE uptake
};

/// Linear-stability bound of the scheme (§3.1, eq 8.16).
///   ForwardEuler: 2/(max chi_hat R0/[Ca]* + V_m/K_m)   (0.01493 s, rat set)
///   ExactRelease: 2 K_m/V_m  (the release is exact; only the FE uptake is bounded)
double calcium_stability_bound(const CalciumParameters& p, CalciumScheme scheme);

/// Forward-Euler positivity bound [Ca]*/(R0 max chi_hat) (7.48e-3 s, rat set):
/// at or below it, 0 <= [Ca] <= [Ca]* for any pulse phase.
double calcium_positivity_bound(const CalciumParameters& p);

/// Per-node arrival (pulse) times in CSR form, as detect_crossings returns them:
/// node j's pulses are times[indptr[j] .. indptr[j+1]), sorted.
struct ArrivalLists {
    const std::int64_t* indptr = nullptr;  ///< n_nodes + 1 entries, indptr[0] = 0
    const double* times = nullptr;         ///< n_times entries
    Index n_nodes = 0;
    Index n_times = 0;                     ///< the size of the times array (indptr[n_nodes] must equal it)
};

/// Throws InputError for a malformed CSR (indptr not starting at 0, decreasing,
/// not ending at n_times), non-finite or unsorted times. Every indptr entry is
/// checked against [0, n_times] before any time is read.
void validate(const ArrivalLists& a);

struct CalciumRunOptions {
    double t_start = 0.0;         ///< t_0 [s]; t_n = t_0 + n dt
    double dt = 0.01;             ///< step [s]
    Index n_steps = 0;            ///< N = round(T/dt) (§0)
    CalciumScheme scheme = CalciumScheme::ForwardEuler;
    bool allow_unstable = false;  ///< run above the stability bound (else StabilityError)
    Index record_every = 0;       ///< > 0: store x at n = 0, k, 2k, ... <= N
    bool has_window = false;      ///< accumulate statistics over t_n in [window_lo, window_hi]
    double window_lo = 0.0;
    double window_hi = 0.0;
    int threads = 0;              ///< OpenMP threads (0: runtime default; capped by resolve_threads)
};

/// Range checks of the options (InputError naming the option).
void validate(const CalciumRunOptions& opt);

/// Caller-owned output buffers (nullptr: not wanted). history has
/// (N/record_every + 1) x n_nodes entries, row-major; the stats n_nodes each.
struct CalciumOutputs {
    double* history = nullptr;
    double* final_ca = nullptr;
    double* mean_ca = nullptr;
    double* min_ca = nullptr;
    double* max_ca = nullptr;
    double* mean_alpha = nullptr;
    double* min_alpha = nullptr;
    double* max_alpha = nullptr;
};

struct CalciumRunInfo {
    Index steps_done = 0;        ///< the states x_0 .. x_{steps_done} are finite and reported
    Index diverged_at_step = -1; ///< first n with a non-finite x_n (any node), -1 if none
    Index diverged_node = -1;
    Index records_written = 0;   ///< rows of history filled
    Index window_samples = 0;    ///< samples that entered the statistics
    bool interrupted = false;    ///< stopped early by an interrupt request (at steps_done)
};

/// Integrate §3 for every node at once. ca0 (n_nodes, may be nullptr: p.ca0 for
/// all). Throws StabilityError when dt exceeds the scheme's stability bound
/// unless allow_unstable; then, if a state turns non-finite, the run is cut at
/// the last step whose state is finite for all nodes (diverged_at_step says where)
/// and every output describes x_0 .. x_{steps_done}: never NaN results. A
/// non-finite state in a run within the bound throws NumericalError.
/// (Inside the statistics window the uptake and alpha share one division by
/// (K_m + x)(x^2 + mu^2), which overflows for |x| > ~1e102: a diverging state
/// becomes non-finite there, far beyond any physical value.)
/// The steps run in chunks over all nodes; between chunks the run polls for
/// an interrupt and calls progress(done, n_steps) (false stops it). Either
/// stops the run at the last complete step: every output then describes
/// x_0 .. x_{steps_done} < N; after an interrupt interrupted = true (the
/// caller reports it).
CalciumRunInfo integrate_calcium(const CalciumParameters& p, const ArrivalLists& arrivals,
                                 const double* ca0, const CalciumRunOptions& opt,
                                 const CalciumOutputs& out, const ProgressFn& progress = nullptr);

/// Number of history rows for N steps: N/record_every + 1 (0 if record_every <= 0).
Index calcium_record_count(Index n_steps, Index record_every);

/// Bytes of the outputs of a run on n_nodes nodes with `n_times` pulses
/// (history, final state, window statistics, the pulse events); the binding
/// refuses a run above the memory budget (require_memory) before allocating.
double calcium_output_bytes(Index n_nodes, Index n_times, const CalciumRunOptions& opt);

}  // namespace myoscale::chemistry
