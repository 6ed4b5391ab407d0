// Calcium kinetics and activation; see calcium.hpp and SPEC.md §3.
#include "myoscale/chemistry/calcium.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::chemistry {

const StructTable<CalciumParameters>& calcium_parameter_table() {
    // The one declaration of the §3.1 parameters; the defaults are the rat set.
    static const StructTable<CalciumParameters> table = [] {
        const std::string src = "SPEC.md §3.1";
        StructTable<CalciumParameters> t("calcium", "Calcium kinetics and activation ([Ca] in umol/mg, t in s)",
                                         "SPEC.md §3.1; dissertation §3.1.4, §8.4");
        t.add(&CalciumParameters::tau1, "tau1", "s", "pulse decay time", src, greater_than(0.0))
            .add(&CalciumParameters::tau2, "tau2", "s", "pulse rise time (must differ from tau1)", src,
                 greater_than(0.0))
            .add(&CalciumParameters::r0, "r0", "umol/mg", "release per pulse at low [Ca] (the pulse integrates to 1)",
                 src, at_least(0.0))
            .add(&CalciumParameters::ca_star, "ca_star", "umol/mg", "saturation concentration [Ca]*", src,
                 greater_than(0.0))
            .add(&CalciumParameters::vm, "vm", "umol/mg/s", "maximal uptake rate V_m", src, at_least(0.0))
            .add(&CalciumParameters::km, "km", "umol/mg",
                 "Michaelis constant K_m (printed as '/s' in §8.4; it is a concentration)", src, greater_than(0.0))
            .add(&CalciumParameters::ca0, "ca0", "umol/mg", "initial [Ca], 0 <= ca0 <= ca_star", src, at_least(0.0))
            .add(&CalciumParameters::mu, "mu", "umol/mg", "half-activation concentration of alpha", src,
                 greater_than(0.0))
            .with_set("rat", "rat muscle (the defaults)",
                      "SPEC.md §3.1 table (dissertation §8.4, rat); K_m printed as '/s', it is a concentration", {})
            .with_set("pipeline", "the coupled pipeline: V_m = 0.05, [Ca]0 = 0",
                      "SPEC.md §3.1 '§8.5 set' (dissertation §8.5): V_m = 0.05, K_m = 0.2; [A] [Ca]0 = 0 "
                      "(with [Ca]0 = [Ca]* the release term is identically zero)",
                      {{"vm", 0.05}, {"ca0", 0.0}});
        return t;
    }();
    return table;
}

void validate(const CalciumParameters& p) {
    calcium_parameter_table().validate(p);
    if (p.tau1 == p.tau2)
        throw InputError("calcium.tau1 and calcium.tau2 must differ (the pulse (exp(-t/tau1) - exp(-t/tau2))/"
                         "(tau1 - tau2) is undefined for tau1 == tau2), got " + format_number(p.tau1) + " s for both");
    if (p.ca0 > p.ca_star)
        throw InputError("calcium.ca0 = " + format_number(p.ca0) + " umol/mg must not exceed ca_star (" +
                         format_number(p.ca_star) + " umol/mg): 0 <= [Ca] <= [Ca]* is the physical range of the model");
}

void validate(const CalciumRunOptions& opt) {
    require_finite("t_start", opt.t_start);
    require_positive("dt", opt.dt);
    require_at_least("n_steps", opt.n_steps, 1);
    require_at_least("record_every", opt.record_every, 0);
    if (opt.has_window) {
        require_finite("window start", opt.window_lo);
        require_finite("window end", opt.window_hi);
        if (!(opt.window_lo <= opt.window_hi))
            throw InputError("window must satisfy start <= end, got [" + format_number(opt.window_lo) + ", " +
                             format_number(opt.window_hi) + "]");
    }
}

double calcium_pulse(double t, double tau1, double tau2) {
    if (!(t > 0.0)) return 0.0;  // H(t) first: exp(-t/tau2) overflows for t << 0
    return (std::exp(-t / tau1) - std::exp(-t / tau2)) / (tau1 - tau2);
}

namespace {

/// integral of chi_hat over [0, s], s >= 0, with expm1 to keep small s accurate.
inline double pulse_integral_from_zero(double s, double tau1, double tau2) {
    if (!(s > 0.0)) return 0.0;
    return (-tau1 * std::expm1(-s / tau1) + tau2 * std::expm1(-s / tau2)) / (tau1 - tau2);
}

}  // namespace

double calcium_pulse_integral(double a, double b, double tau1, double tau2) {
    if (!(a <= b))
        throw InputError("pulse integral: the interval must satisfy a <= b, got [" + format_number(a) + ", " +
                         format_number(b) + "]");
    return pulse_integral_from_zero(b, tau1, tau2) - pulse_integral_from_zero(a, tau1, tau2);
}

double calcium_pulse_peak_time(double tau1, double tau2) {
    return tau1 * tau2 * std::log(tau1 / tau2) / (tau1 - tau2);
}

double calcium_pulse_max(double tau1, double tau2) {
    return calcium_pulse(calcium_pulse_peak_time(tau1, tau2), tau1, tau2);
}

double calcium_pulse_train(double t, const double* arrivals, Index n_arrivals, double tau1, double tau2) {
    double chi = 0.0;
    for (Index i = 0; i < n_arrivals; ++i) chi += calcium_pulse(t - arrivals[i], tau1, tau2);
    return chi;
}

double calcium_stability_bound(const CalciumParameters& p, CalciumScheme scheme) {
    validate(p);
    if (scheme == CalciumScheme::ExactRelease)
        return p.vm > 0.0 ? 2.0 * p.km / p.vm : std::numeric_limits<double>::infinity();
    const double rate = calcium_pulse_max(p.tau1, p.tau2) * p.r0 / p.ca_star + p.vm / p.km;
    return rate > 0.0 ? 2.0 / rate : std::numeric_limits<double>::infinity();
}

double calcium_positivity_bound(const CalciumParameters& p) {
    validate(p);
    const double rate = p.r0 * calcium_pulse_max(p.tau1, p.tau2);
    return rate > 0.0 ? p.ca_star / rate : std::numeric_limits<double>::infinity();
}

void validate(const ArrivalLists& a) {
    require_at_least("number of nodes", a.n_nodes, 1);
    require_at_least("number of arrival times", a.n_times, 0);
    if (!a.indptr || (a.n_times > 0 && !a.times)) throw InputError("arrival lists: indptr/times must not be null");
    if (a.indptr[0] != 0)
        throw InputError("arrival indptr must start at 0, got " + std::to_string(a.indptr[0]));
    // Every entry within [0, n_times] before any time is read (issue #10 item 1).
    for (Index j = 0; j < a.n_nodes; ++j) {
        if (a.indptr[j + 1] < a.indptr[j])
            throw InputError("arrival indptr must be non-decreasing: entry " + std::to_string(j + 1) + " (" +
                             std::to_string(a.indptr[j + 1]) + ") follows " + std::to_string(a.indptr[j]));
        if (a.indptr[j + 1] > a.n_times)
            throw InputError("arrival indptr entry " + std::to_string(j + 1) + " (" + std::to_string(a.indptr[j + 1]) +
                             ") exceeds the number of arrival times (" + std::to_string(a.n_times) + ")");
    }
    if (a.indptr[a.n_nodes] != a.n_times)
        throw InputError("arrival indptr must end at the number of arrival times (" + std::to_string(a.n_times) +
                         "), got " + std::to_string(a.indptr[a.n_nodes]));
    for (Index j = 0; j < a.n_nodes; ++j) {
        for (std::int64_t k = a.indptr[j]; k < a.indptr[j + 1]; ++k) {
            if (!std::isfinite(a.times[k]))
                throw InputError("arrival times of node " + std::to_string(j) + " have a non-finite entry (" +
                                 format_number(a.times[k]) + ")");
            if (k > a.indptr[j] && a.times[k] < a.times[k - 1])
                throw InputError("arrival times of node " + std::to_string(j) + " must be sorted: " +
                                 format_number(a.times[k]) + " follows " + format_number(a.times[k - 1]));
        }
    }
}

Index calcium_record_count(Index n_steps, Index record_every) {
    return record_every > 0 ? n_steps / record_every + 1 : 0;
}

namespace {

constexpr Index kBlock = 256;  // nodes per block: the block's state stays in L1 over all steps

struct StepConstants {
    double dt, d1, d2, c;   // decay factors per step, 1/(tau1 - tau2)
    double w1, w2;          // integral weights tau_k (1 - d_k) for the exact-release step
    double inv_cs, mu2;
};

/// One step of accumulator decay, flushed to 0 below 1e-280: a decayed pulse
/// would otherwise spend several steps as a subnormal number, which costs
/// ~100x per operation on x86, and its contribution (< 1e-277 /s) is nil.
constexpr double kFlush = 1e-280;
inline double decay(double a, double d) {
    const double r = a * d;
    return r >= kFlush ? r : 0.0;
}

struct Window {
    Index lo = 1, hi = 0;  // steps n in [lo, hi] are sampled (empty if lo > hi)
    bool contains(Index n) const { return n >= lo && n <= hi; }
};

/// The state of one block of nodes [j0, j0 + nb) between chunks of steps:
/// [Ca], the pulse accumulators, the window statistics and the block's pulses
/// in time order (ties by node; O(1) work per pulse), with the next one e.
struct BlockState {
    double x[kBlock], A[kBlock], Bq[kBlock];
    double s_ca[kBlock], mn_ca[kBlock], mx_ca[kBlock], s_al[kBlock], mn_al[kBlock], mx_al[kBlock];
    std::vector<std::pair<double, Index>> ev;
    size_t e = 0;
};

/// The state at t_0 (pulses at or before t_0 already contribute to chi(t_0)).
void init_block(BlockState& st, const CalciumParameters& p, const ArrivalLists& arr, const double* ca0,
                const CalciumRunOptions& opt, Index j0, Index nb) {
    st.ev.clear();
    st.ev.reserve(static_cast<size_t>(arr.indptr[j0 + nb] - arr.indptr[j0]));
    for (Index j = 0; j < nb; ++j)
        for (std::int64_t q = arr.indptr[j0 + j]; q < arr.indptr[j0 + j + 1]; ++q) st.ev.emplace_back(arr.times[q], j);
    std::sort(st.ev.begin(), st.ev.end());
    st.e = 0;
    const double t0 = opt.t_start;
    for (Index j = 0; j < nb; ++j) {
        st.x[j] = ca0 ? ca0[j0 + j] : p.ca0;
        st.A[j] = 0.0;
        st.Bq[j] = 0.0;
        st.s_ca[j] = st.s_al[j] = 0.0;
        st.mn_ca[j] = st.mn_al[j] = std::numeric_limits<double>::infinity();
        st.mx_ca[j] = st.mx_al[j] = -std::numeric_limits<double>::infinity();
    }
    for (; st.e < st.ev.size() && st.ev[st.e].first <= t0; ++st.e) {
        const double s = t0 - st.ev[st.e].first;
        st.A[st.ev[st.e].second] += std::exp(-s / p.tau1);
        st.Bq[st.ev[st.e].second] += std::exp(-s / p.tau2);
    }
}

/// Steps n_begin..n_end - 1 of one block, from st (updated). Returns the first
/// step whose state is non-finite for some node of the block (and that node),
/// or -1. With check_each_step it stops there; otherwise the check is made
/// once at n_end (a non-finite state stays non-finite: inf turns into NaN
/// through inf/inf in the uptake and NaN propagates), so that the caller can
/// re-run the block with checks to locate the step.
// The block kernel is compiled twice on x86-64 with GCC: for AVX2 (4 doubles
// per vector; chosen at load time when the CPU has it) and for the baseline
// (SSE2). AVX2 without FMA, so both clones round identically (no contraction).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define MYOSCALE_CALCIUM_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MYOSCALE_CALCIUM_CLONES
#endif

MYOSCALE_CALCIUM_CLONES
std::pair<Index, Index> run_block(BlockState& st, const CalciumParameters& p, const ArrivalLists& arr,
                                  const CalciumRunOptions& opt, const CalciumOutputs& out, const StepConstants& k,
                                  const Window& win, Index j0, Index nb, Index n_begin, Index n_end,
                                  bool check_each_step) {
    const Index n_nodes = arr.n_nodes;
    // The state lives on the stack during the chunk (it stays in L1 and the
    // compiler sees no aliasing), and goes back to st at the end.
    double x[kBlock], A[kBlock], Bq[kBlock], X[kBlock];
    double s_ca[kBlock], mn_ca[kBlock], mx_ca[kBlock], s_al[kBlock], mn_al[kBlock], mx_al[kBlock];
    std::copy(st.x, st.x + nb, x);
    std::copy(st.A, st.A + nb, A);
    std::copy(st.Bq, st.Bq + nb, Bq);
    std::copy(st.s_ca, st.s_ca + nb, s_ca);
    std::copy(st.mn_ca, st.mn_ca + nb, mn_ca);
    std::copy(st.mx_ca, st.mx_ca + nb, mx_ca);
    std::copy(st.s_al, st.s_al + nb, s_al);
    std::copy(st.mn_al, st.mn_al + nb, mn_al);
    std::copy(st.mx_al, st.mx_al + nb, mx_al);
    const auto& ev = st.ev;
    size_t e = st.e;
    const double t0 = opt.t_start;

    auto record = [&](Index n) {
        if (out.history && opt.record_every > 0 && n % opt.record_every == 0) {
            double* row = out.history + (n / opt.record_every) * n_nodes + j0;
            for (Index j = 0; j < nb; ++j) row[j] = x[j];
        }
    };
    auto accumulate = [&](Index j, double xv, double al) {
        s_ca[j] += xv;
        mn_ca[j] = xv < mn_ca[j] ? xv : mn_ca[j];
        mx_ca[j] = xv > mx_ca[j] ? xv : mx_ca[j];
        s_al[j] += al;
        mn_al[j] = al < mn_al[j] ? al : mn_al[j];
        mx_al[j] = al > mx_al[j] ? al : mx_al[j];
    };
    auto observe = [&](Index n) {
        if (!win.contains(n)) return;
        for (Index j = 0; j < nb; ++j) {
            const double xv = x[j];
            const double x2 = xv * xv;
            accumulate(j, xv, x2 / (x2 + k.mu2));
        }
    };
    auto first_bad = [&]() -> Index {
        for (Index j = 0; j < nb; ++j)
            if (!std::isfinite(x[j])) return j;
        return -1;
    };

    // Forward-Euler constants: x += g (A - B)(1 - x/[Ca]*) - h x/(K_m + x).
    const double g = k.dt * p.r0 * k.c, h = k.dt * p.vm, km = p.km, cs = p.ca_star, r0 = p.r0, vm = p.vm;
    Index bad_step = -1, bad_node = -1;
    for (Index n = n_begin; n < n_end; ++n) {
        record(n);
        const double t_next = t0 + static_cast<double>(n + 1) * k.dt;
        if (opt.scheme == CalciumScheme::ForwardEuler) {
            // §3.2: chi at t_n, from the accumulators, then decay them to t_{n+1}.
            if (win.contains(n)) {
                // Sampled step: alpha(x_n) and the uptake share one division,
                // 1/((K_m + x)(x^2 + mu^2)) (division throughput bounds this loop).
                for (Index j = 0; j < nb; ++j) {
                    const double xv = x[j];
                    const double den1 = km + xv, x2 = xv * xv, den2 = x2 + k.mu2;
                    const double inv = 1.0 / (den1 * den2);
                    accumulate(j, xv, x2 * den1 * inv);
                    x[j] = xv + g * (A[j] - Bq[j]) * (1.0 - xv * k.inv_cs) - h * (xv * den2 * inv);
                    A[j] = decay(A[j], k.d1);
                    Bq[j] = decay(Bq[j], k.d2);
                }
            } else {
                for (Index j = 0; j < nb; ++j) {
                    const double xv = x[j];
                    x[j] = xv + g * (A[j] - Bq[j]) * (1.0 - xv * k.inv_cs) - h * (xv / (km + xv));
                    A[j] = decay(A[j], k.d1);
                    Bq[j] = decay(Bq[j], k.d2);
                }
            }
            for (; e < ev.size() && ev[e].first <= t_next; ++e) {
                const double s = t_next - ev[e].first;
                A[ev[e].second] += std::exp(-s / p.tau1);
                Bq[ev[e].second] += std::exp(-s / p.tau2);
            }
        } else {
            observe(n);
            // X = exact integral of chi over [t_n, t_{n+1}]: old pulses from
            // the accumulators, pulses arriving inside the step from their start.
            for (Index j = 0; j < nb; ++j) {
                X[j] = k.c * (k.w1 * A[j] - k.w2 * Bq[j]);
                A[j] = decay(A[j], k.d1);
                Bq[j] = decay(Bq[j], k.d2);
            }
            for (; e < ev.size() && ev[e].first <= t_next; ++e) {
                const double s = t_next - ev[e].first;
                const Index j = ev[e].second;
                X[j] += pulse_integral_from_zero(s, p.tau1, p.tau2);
                A[j] += std::exp(-s / p.tau1);
                Bq[j] += std::exp(-s / p.tau2);
            }
            // dx/dt = R0 chi (1 - x/[Ca]*) is linear in x: exact solution over the
            // step, then forward-Euler uptake from the released state.
            for (Index j = 0; j < nb; ++j) {
                const double xr = cs - (cs - x[j]) * std::exp(-r0 * X[j] * k.inv_cs);
                x[j] = xr - k.dt * vm * xr / (km + xr);
            }
        }
        if (check_each_step) {
            const Index jb = first_bad();
            if (jb >= 0) {
                bad_step = n + 1;
                bad_node = j0 + jb;
                break;
            }
        }
    }
    if (!check_each_step) {
        const Index jb = first_bad();
        if (jb >= 0) {
            bad_step = n_end;  // somewhere in n_begin + 1..n_end; the caller re-runs to find it
            bad_node = j0 + jb;
        }
    }
    std::copy(x, x + nb, st.x);
    std::copy(A, A + nb, st.A);
    std::copy(Bq, Bq + nb, st.Bq);
    std::copy(s_ca, s_ca + nb, st.s_ca);
    std::copy(mn_ca, mn_ca + nb, st.mn_ca);
    std::copy(mx_ca, mx_ca + nb, st.mx_ca);
    std::copy(s_al, s_al + nb, st.s_al);
    std::copy(mn_al, mn_al + nb, st.mn_al);
    std::copy(mx_al, mx_al + nb, st.mx_al);
    st.e = e;
    return {bad_step, bad_node};
}

/// The outputs of a block whose state is x_{n_last}: the last history row,
/// the last window sample, the final state and the statistics.
void finish_block(BlockState& st, const CalciumRunOptions& opt, const CalciumOutputs& out, const StepConstants& k,
                  const Window& win, Index n_nodes, Index j0, Index nb, Index n_last) {
    if (out.history && opt.record_every > 0 && n_last % opt.record_every == 0) {
        double* row = out.history + (n_last / opt.record_every) * n_nodes + j0;
        for (Index j = 0; j < nb; ++j) row[j] = st.x[j];
    }
    if (win.contains(n_last)) {
        for (Index j = 0; j < nb; ++j) {
            const double xv = st.x[j];
            const double x2 = xv * xv;
            const double al = x2 / (x2 + k.mu2);
            st.s_ca[j] += xv;
            st.mn_ca[j] = xv < st.mn_ca[j] ? xv : st.mn_ca[j];
            st.mx_ca[j] = xv > st.mx_ca[j] ? xv : st.mx_ca[j];
            st.s_al[j] += al;
            st.mn_al[j] = al < st.mn_al[j] ? al : st.mn_al[j];
            st.mx_al[j] = al > st.mx_al[j] ? al : st.mx_al[j];
        }
    }
    const Index hi = std::min(win.hi, n_last);
    const Index cnt = hi >= win.lo ? hi - win.lo + 1 : 0;
    for (Index j = 0; j < nb; ++j) {
        const Index g = j0 + j;
        if (out.final_ca) out.final_ca[g] = st.x[j];
        if (cnt > 0) {
            if (out.mean_ca) out.mean_ca[g] = st.s_ca[j] / static_cast<double>(cnt);
            if (out.min_ca) out.min_ca[g] = st.mn_ca[j];
            if (out.max_ca) out.max_ca[g] = st.mx_ca[j];
            if (out.mean_alpha) out.mean_alpha[g] = st.s_al[j] / static_cast<double>(cnt);
            if (out.min_alpha) out.min_alpha[g] = st.mn_al[j];
            if (out.max_alpha) out.max_alpha[g] = st.mx_al[j];
        }
    }
}

/// Node-steps per chunk between interrupt polls (~10-30 ms of work).
constexpr Index kChunkWork = Index(1) << 22;

struct Pass {
    Index bad_step = -1, bad_node = -1;  ///< earliest non-finite state, or -1
    Index steps_done = 0;                ///< the outputs describe x_0 .. x_{steps_done}
    bool stopped = false;                ///< interrupt or progress returned false
    bool interrupted = false;            ///< stopped by an interrupt request
};

/// Every block over steps 0..n_steps. With `poll`, the steps run in chunks
/// over all blocks, and between chunks the run stops on an interrupt request
/// or when progress returns false (the outputs then describe the last chunk's
/// end). A non-finite state ends the pass at once with its (step, node); the
/// outputs are then incomplete (the caller re-runs to the last finite step).
Pass run_all(const CalciumParameters& p, const ArrivalLists& arr, const double* ca0, const CalciumRunOptions& opt,
             const CalciumOutputs& out, const StepConstants& k, const Window& win, Index n_steps, bool poll,
             const ProgressFn& progress) {
    const Index n_blocks = (arr.n_nodes + kBlock - 1) / kBlock;
    const int threads = resolve_threads(opt.threads);
    std::vector<BlockState> states(static_cast<size_t>(n_blocks));
    auto block = [&](Index b) { return std::pair<Index, Index>{b * kBlock, std::min(kBlock, arr.n_nodes - b * kBlock)}; };
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
    for (Index b = 0; b < n_blocks; ++b) {
        const auto [j0, nb] = block(b);
        init_block(states[static_cast<size_t>(b)], p, arr, ca0, opt, j0, nb);
    }
    const Index chunk = poll ? std::max<Index>(1, kChunkWork / std::max<Index>(1, arr.n_nodes)) : n_steps;
    std::vector<Index> bad_step(static_cast<size_t>(n_blocks), -1), bad_node(static_cast<size_t>(n_blocks), -1);
    Pass pass;
    Index n = 0;
    while (n < n_steps) {
        const Index n1 = std::min(n_steps, n + chunk);
        bool any_bad = false;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads) reduction(|| : any_bad)
        for (Index b = 0; b < n_blocks; ++b) {
            const auto [j0, nb] = block(b);
            const auto r = run_block(states[static_cast<size_t>(b)], p, arr, opt, out, k, win, j0, nb, n, n1, false);
            bad_step[static_cast<size_t>(b)] = r.first;
            bad_node[static_cast<size_t>(b)] = r.second;
            any_bad = any_bad || r.first >= 0;
        }
        if (any_bad) {
            // Rare path (unstable runs): locate the first non-finite step of each bad block.
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
            for (Index b = 0; b < n_blocks; ++b) {
                if (bad_step[static_cast<size_t>(b)] < 0) continue;
                const auto [j0, nb] = block(b);
                BlockState fresh;
                init_block(fresh, p, arr, ca0, opt, j0, nb);
                const auto r = run_block(fresh, p, arr, opt, out, k, win, j0, nb, 0, n1, true);
                bad_step[static_cast<size_t>(b)] = r.first;
                bad_node[static_cast<size_t>(b)] = r.second;
            }
            for (Index b = 0; b < n_blocks; ++b) {
                const Index s = bad_step[static_cast<size_t>(b)];
                if (s >= 0 && (pass.bad_step < 0 || s < pass.bad_step)) {
                    pass.bad_step = s;
                    pass.bad_node = bad_node[static_cast<size_t>(b)];
                }
            }
            return pass;
        }
        n = n1;
        if (poll && n < n_steps) {
            pass.interrupted = interrupt_requested();
            if (pass.interrupted || (progress && !progress(n, n_steps))) {
                pass.stopped = true;
                break;
            }
        }
    }
    pass.steps_done = n;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
    for (Index b = 0; b < n_blocks; ++b) {
        const auto [j0, nb] = block(b);
        finish_block(states[static_cast<size_t>(b)], opt, out, k, win, arr.n_nodes, j0, nb, n);
    }
    if (poll && !pass.stopped && progress) progress(n_steps, n_steps);
    return pass;
}

}  // namespace

double calcium_output_bytes(Index n_nodes, Index n_times, const CalciumRunOptions& opt) {
    const double nodes = static_cast<double>(std::max<Index>(n_nodes, 0));
    const double rows = static_cast<double>(calcium_record_count(std::max<Index>(opt.n_steps, 0), opt.record_every));
    const double blocks = std::ceil(nodes / static_cast<double>(kBlock));
    return 8.0 * rows * nodes + 8.0 * nodes * (opt.has_window ? 7.0 : 1.0) +
           blocks * static_cast<double>(sizeof(BlockState)) + 16.0 * static_cast<double>(std::max<Index>(n_times, 0));
}

CalciumRunInfo integrate_calcium(const CalciumParameters& p, const ArrivalLists& arrivals, const double* ca0,
                                 const CalciumRunOptions& opt, const CalciumOutputs& out, const ProgressFn& progress) {
    validate(p);
    validate(arrivals);
    validate(opt);
    if (ca0) {
        for (Index j = 0; j < arrivals.n_nodes; ++j) {
            if (!(std::isfinite(ca0[j]) && ca0[j] >= 0.0 && ca0[j] <= p.ca_star))
                throw InputError("ca0 of node " + std::to_string(j) + " (" + format_number(ca0[j]) +
                                 ") must lie in [0, ca_star = " + format_number(p.ca_star) + "]");
        }
    }
    const double bound = calcium_stability_bound(p, opt.scheme);
    if (opt.dt > bound && !opt.allow_unstable) {
        const char* which = opt.scheme == CalciumScheme::ForwardEuler
                                ? "forward-Euler stability bound dt_c = 2/(max chi_hat R0/[Ca]* + V_m/K_m)"
                                : "uptake stability bound 2 K_m/V_m of the exact-release scheme";
        throw StabilityError("dt = " + format_number(opt.dt) + " s exceeds the " + which + " = " +
                             format_number(bound) + " s (SPEC.md §3.1); use dt <= " + format_number(bound) +
                             " or pass allow_unstable=True to run anyway");
    }

    StepConstants k;
    k.dt = opt.dt;
    k.d1 = std::exp(-opt.dt / p.tau1);
    k.d2 = std::exp(-opt.dt / p.tau2);
    k.c = 1.0 / (p.tau1 - p.tau2);
    k.w1 = -p.tau1 * std::expm1(-opt.dt / p.tau1);
    k.w2 = -p.tau2 * std::expm1(-opt.dt / p.tau2);
    k.inv_cs = 1.0 / p.ca_star;
    k.mu2 = p.mu * p.mu;

    Window win;
    if (opt.has_window) {
        // Samples t_n in [lo, hi]; a relative tolerance absorbs t_n = t_0 + n dt rounding.
        const double flo = (opt.window_lo - opt.t_start) / opt.dt, fhi = (opt.window_hi - opt.t_start) / opt.dt;
        win.lo = std::max<Index>(0, static_cast<Index>(std::ceil(flo - 1e-9 * std::max(1.0, std::abs(flo)))));
        win.hi = std::min<Index>(opt.n_steps,
                                 static_cast<Index>(std::floor(fhi + 1e-9 * std::max(1.0, std::abs(fhi)))));
        if (win.lo > win.hi)
            throw InputError("window [" + format_number(opt.window_lo) + ", " + format_number(opt.window_hi) +
                             "] contains no time step of the run [" + format_number(opt.t_start) + ", " +
                             format_number(opt.t_start + opt.n_steps * opt.dt) + "]");
    }

    CalciumRunInfo info;
    const Pass pass = run_all(p, arrivals, ca0, opt, out, k, win, opt.n_steps, true, progress);
    info.steps_done = pass.steps_done;
    info.interrupted = pass.interrupted;
    if (pass.bad_step >= 0) {
        if (!opt.allow_unstable)
            throw NumericalError("calcium state turned non-finite at step " + std::to_string(pass.bad_step) +
                                 " (t = " + format_number(opt.t_start + pass.bad_step * opt.dt) + " s) at node " +
                                 std::to_string(pass.bad_node) + " although dt is within the stability bound");
        info.diverged_at_step = pass.bad_step;
        info.diverged_node = pass.bad_node;
        info.steps_done = pass.bad_step - 1;
        // Re-run to the last state that is finite for every node, so that every
        // output (history, statistics, final state) describes the same run.
        run_all(p, arrivals, ca0, opt, out, k, win, info.steps_done, false, nullptr);
    }
    info.records_written = calcium_record_count(info.steps_done, opt.record_every);
    const Index hi = std::min(win.hi, info.steps_done);
    info.window_samples = opt.has_window && hi >= win.lo ? hi - win.lo + 1 : 0;
    return info;
}

}  // namespace myoscale::chemistry
