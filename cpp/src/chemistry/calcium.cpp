// Calcium kinetics and activation; see calcium.hpp and SPEC.md §3.
#include "myoscale/chemistry/calcium.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/validate.hpp"

#ifdef MYOSCALE_HAVE_OPENMP
#include <omp.h>
#endif

namespace myoscale {

void validate(const CalciumParameters& p) {
    require_positive("tau1", p.tau1);
    require_positive("tau2", p.tau2);
    if (p.tau1 == p.tau2)
        throw InputError("tau1 and tau2 must differ (the pulse (exp(-t/tau1) - exp(-t/tau2))/(tau1 - tau2) "
                         "is undefined for tau1 == tau2), got " + format_number(p.tau1) + " for both");
    require_nonnegative("r0 (release rate constant)", p.r0);
    require_positive("ca_star (saturation concentration [Ca]*)", p.ca_star);
    require_nonnegative("vm (uptake rate V_m)", p.vm);
    require_positive("km (Michaelis constant K_m)", p.km);
    require_nonnegative("ca0 (initial concentration)", p.ca0);
    if (p.ca0 > p.ca_star)
        throw InputError("ca0 (" + format_number(p.ca0) + ") must not exceed ca_star (" + format_number(p.ca_star) +
                         "): 0 <= [Ca] <= [Ca]* is the physical range of the model");
    require_positive("mu (half-activation concentration)", p.mu);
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

void validate(const ArrivalLists& a, Index n_times) {
    require_at_least("number of nodes", a.n_nodes, 1);
    if (!a.indptr || (n_times > 0 && !a.times)) throw InputError("arrival lists: indptr/times must not be null");
    if (a.indptr[0] != 0)
        throw InputError("arrival indptr must start at 0, got " + std::to_string(a.indptr[0]));
    for (Index j = 0; j < a.n_nodes; ++j)
        if (a.indptr[j + 1] < a.indptr[j])
            throw InputError("arrival indptr must be non-decreasing: entry " + std::to_string(j + 1) + " (" +
                             std::to_string(a.indptr[j + 1]) + ") follows " + std::to_string(a.indptr[j]));
    if (a.indptr[a.n_nodes] != n_times)
        throw InputError("arrival indptr must end at the number of arrival times (" + std::to_string(n_times) +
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

/// One block of nodes [j0, j0 + nb) integrated over steps 0..n_steps. Returns
/// the first step whose state is non-finite for some node of the block (and
/// that node), or -1. With check_each_step it stops there; otherwise the check
/// is made once at the end (a non-finite state stays non-finite: inf turns
/// into NaN through inf/inf in the uptake and NaN propagates), so that the
/// caller can re-run the block with checks to locate the step.
// The block kernel is compiled twice on x86-64 with GCC: for AVX2 (4 doubles
// per vector; chosen at load time when the CPU has it) and for the baseline
// (SSE2). AVX2 without FMA, so both clones round identically (no contraction).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define MYOSCALE_CALCIUM_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define MYOSCALE_CALCIUM_CLONES
#endif

MYOSCALE_CALCIUM_CLONES
std::pair<Index, Index> run_block(const CalciumParameters& p, const ArrivalLists& arr, const double* ca0,
                                  const CalciumRunOptions& opt, const CalciumOutputs& out, const StepConstants& k,
                                  const Window& win, Index j0, Index nb, Index n_steps, bool check_each_step) {
    const Index n_nodes = arr.n_nodes;
    double x[kBlock], A[kBlock], Bq[kBlock], X[kBlock];
    double s_ca[kBlock], mn_ca[kBlock], mx_ca[kBlock], s_al[kBlock], mn_al[kBlock], mx_al[kBlock];

    // The block's pulses in time order (ties by node): O(1) work per pulse.
    std::vector<std::pair<double, Index>> ev;
    ev.reserve(static_cast<size_t>(arr.indptr[j0 + nb] - arr.indptr[j0]));
    for (Index j = 0; j < nb; ++j)
        for (std::int64_t q = arr.indptr[j0 + j]; q < arr.indptr[j0 + j + 1]; ++q) ev.emplace_back(arr.times[q], j);
    std::sort(ev.begin(), ev.end());
    size_t e = 0;

    const double t0 = opt.t_start;
    for (Index j = 0; j < nb; ++j) {
        x[j] = ca0 ? ca0[j0 + j] : p.ca0;
        A[j] = 0.0;
        Bq[j] = 0.0;
        s_ca[j] = s_al[j] = 0.0;
        mn_ca[j] = mn_al[j] = std::numeric_limits<double>::infinity();
        mx_ca[j] = mx_al[j] = -std::numeric_limits<double>::infinity();
    }
    // Pulses at or before t_0 already contribute to chi(t_0).
    for (; e < ev.size() && ev[e].first <= t0; ++e) {
        const double s = t0 - ev[e].first;
        A[ev[e].second] += std::exp(-s / p.tau1);
        Bq[ev[e].second] += std::exp(-s / p.tau2);
    }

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
    Index n = 0;
    for (; n < n_steps; ++n) {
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
    if (bad_step < 0) {
        record(n_steps);
        observe(n_steps);
    }
    if (!check_each_step) {
        const Index jb = first_bad();
        if (jb >= 0) {
            bad_step = n_steps;  // somewhere in 1..n_steps; the caller re-runs to find it
            bad_node = j0 + jb;
        }
    }
    for (Index j = 0; j < nb; ++j) {
        const Index g = j0 + j;
        if (out.final_ca) out.final_ca[g] = x[j];
        const Index hi = std::min(win.hi, n_steps);
        const Index cnt = hi >= win.lo ? hi - win.lo + 1 : 0;
        if (cnt > 0) {
            if (out.mean_ca) out.mean_ca[g] = s_ca[j] / static_cast<double>(cnt);
            if (out.min_ca) out.min_ca[g] = mn_ca[j];
            if (out.max_ca) out.max_ca[g] = mx_ca[j];
            if (out.mean_alpha) out.mean_alpha[g] = s_al[j] / static_cast<double>(cnt);
            if (out.min_alpha) out.min_alpha[g] = mn_al[j];
            if (out.max_alpha) out.max_alpha[g] = mx_al[j];
        }
    }
    return {bad_step, bad_node};
}

/// Runs every block over n_steps; returns the earliest (step, node) with a
/// non-finite state, or (-1, -1).
std::pair<Index, Index> run_all(const CalciumParameters& p, const ArrivalLists& arr, const double* ca0,
                                const CalciumRunOptions& opt, const CalciumOutputs& out, const StepConstants& k,
                                const Window& win, Index n_steps) {
    const Index n_blocks = (arr.n_nodes + kBlock - 1) / kBlock;
    std::vector<Index> bad_step(static_cast<size_t>(n_blocks), -1), bad_node(static_cast<size_t>(n_blocks), -1);
#ifdef MYOSCALE_HAVE_OPENMP
    const int threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
#endif
    for (Index b = 0; b < n_blocks; ++b) {
        const Index j0 = b * kBlock;
        const Index nb = std::min(kBlock, arr.n_nodes - j0);
        auto r = run_block(p, arr, ca0, opt, out, k, win, j0, nb, n_steps, false);
        // Rare path (unstable runs): locate the first non-finite step of this block.
        if (r.first >= 0) r = run_block(p, arr, ca0, opt, out, k, win, j0, nb, n_steps, true);
        bad_step[static_cast<size_t>(b)] = r.first;
        bad_node[static_cast<size_t>(b)] = r.second;
    }
    std::pair<Index, Index> worst{-1, -1};
    for (Index b = 0; b < n_blocks; ++b) {
        const Index s = bad_step[static_cast<size_t>(b)];
        if (s >= 0 && (worst.first < 0 || s < worst.first)) worst = {s, bad_node[static_cast<size_t>(b)]};
    }
    return worst;
}

}  // namespace

CalciumRunInfo integrate_calcium(const CalciumParameters& p, const ArrivalLists& arrivals, const double* ca0,
                                 const CalciumRunOptions& opt, const CalciumOutputs& out) {
    validate(p);
    if (!arrivals.indptr) throw InputError("arrival lists: indptr must not be null");
    validate(arrivals, arrivals.indptr[std::max<Index>(arrivals.n_nodes, 0)]);
    require_finite("t_start", opt.t_start);
    require_positive("dt", opt.dt);
    require_at_least("n_steps", opt.n_steps, 1);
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
        require_finite("window start", opt.window_lo);
        require_finite("window end", opt.window_hi);
        if (!(opt.window_lo <= opt.window_hi))
            throw InputError("window must satisfy start <= end, got [" + format_number(opt.window_lo) + ", " +
                             format_number(opt.window_hi) + "]");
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
    auto bad = run_all(p, arrivals, ca0, opt, out, k, win, opt.n_steps);
    info.steps_done = opt.n_steps;
    if (bad.first >= 0) {
        if (!opt.allow_unstable)
            throw NumericalError("calcium state turned non-finite at step " + std::to_string(bad.first) +
                                 " (t = " + format_number(opt.t_start + bad.first * opt.dt) + " s) at node " +
                                 std::to_string(bad.second) + " although dt is within the stability bound");
        info.diverged_step = bad.first;
        info.diverged_node = bad.second;
        info.steps_done = bad.first - 1;
        // Re-run to the last state that is finite for every node, so that every
        // output (history, statistics, final state) describes the same run.
        run_all(p, arrivals, ca0, opt, out, k, win, info.steps_done);
    }
    info.records_written = calcium_record_count(info.steps_done, opt.record_every);
    const Index hi = std::min(win.hi, info.steps_done);
    info.window_samples = opt.has_window && hi >= win.lo ? hi - win.lo + 1 : 0;
    return info;
}

}  // namespace myoscale
