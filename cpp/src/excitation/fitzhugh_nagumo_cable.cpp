// FitzHugh-Nagumo cable: FTCS, predictor-corrector and BTCS-Newton steps and
// the run driver with snapshots, probes and divergence handling (SPEC.md §1.3).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/core/tridiagonal.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

namespace myoscale::excitation {

namespace {

inline bool is_finite_fast(double x) { return std::fabs(x) <= DBL_MAX; }  // false for NaN and Inf

/// Exponent bits of x plus one exponent step: the sign bit of the result is set
/// iff x is Inf or NaN. OR-ing these is an integer reduction the compiler
/// vectorizes (a bool/int flag mixed with doubles blocks GCC's vectorizer).
inline std::uint64_t non_finite_bits(double x) {
    std::uint64_t u;
    std::memcpy(&u, &x, sizeof u);
    return (u & 0x7ff0000000000000ULL) + 0x0010000000000000ULL;
}
constexpr std::uint64_t kSignBit = 0x8000000000000000ULL;

/// c1 Lap_N V at node m with Neumann ghosts (V_{-1} = V_1, V_{M+1} = V_{M-1}); r = c1/dx^2.
inline double neumann_laplacian(const double* v, Index m, Index n, double r) {
    if (m == 0) return r * 2.0 * (v[1] - v[0]);
    if (m == n - 1) return r * 2.0 * (v[n - 2] - v[n - 1]);
    return r * (v[m - 1] - 2.0 * v[m] + v[m + 1]);
}

// Compile the fused pass also for AVX2+FMA and pick at load time (GCC/Clang
// function multiversioning): the pass is compute-heavy enough (cubic, W update)
// that SSE2 alone does not keep up with memory on a loaded core.
#if defined(__x86_64__) && defined(__GNUC__) && __GNUC__ >= 11 && !defined(__clang__) && !defined(__INTEL_COMPILER)
#define MYOSCALE_FHN_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define MYOSCALE_FHN_CLONES
#endif

/// One fused pass: each node reads V (and W) once and writes V' (and W') once.
/// Eq 4.36 with the coefficients folded (one multiply-add chain per node):
///   V' = ks V + kn (V_{m-1} + V_{m+1}) + kc V^3 + kw W,   W' = ws W + wv V + w0
/// with ks = 1 + dt (c2 - 2r), kn = dt r, kc = -dt c3/3, kw = dt c4, r = c1/dx^2,
/// ws = 1 - dt b/c5, wv = -dt/c5, w0 = dt a/c5.
template <bool Frozen>
inline __attribute__((always_inline)) int ftcs_pass_body(const FhnParameters& p, double dt, double r,
                                                         const double* __restrict v, const double* __restrict w,
                                                         double* __restrict vo, double* __restrict wo, Index begin,
                                                         Index end, bool neumann_ends, Index n, double wf) {
    const double ks = 1.0 + dt * (p.c2 - 2.0 * r), kn = dt * r, kc = -dt * p.c3 / 3.0, kw = dt * p.c4;
    const double ws = 1.0 - dt * p.b / p.c5, wv = -dt / p.c5, w0 = dt * p.a / p.c5;
    const double kwf = kw * wf;  // frozen W: a constant source
    std::uint64_t bad = 0;
    auto node = [&](Index m, double nb) {  // nb = V_{m-1} + V_{m+1} with the ghosts substituted
        const double vm = v[m];
        const double out = Frozen ? ks * vm + kn * nb + kc * (vm * vm * vm) + kwf
                                  : ks * vm + kn * nb + kc * (vm * vm * vm) + kw * w[m];
        vo[m] = out;
        if (!Frozen) wo[m] = ws * w[m] + wv * vm + w0;
        bad |= non_finite_bits(out);
    };
    if (neumann_ends) {
        node(0, 2.0 * v[1]);          // ghost V_{-1} = V_1
        node(n - 1, 2.0 * v[n - 2]);  // ghost V_{M+1} = V_{M-1}
    }
    for (Index m = begin; m < end; ++m) node(m, v[m - 1] + v[m + 1]);
    return (bad & kSignBit) != 0;
}

MYOSCALE_FHN_CLONES
int ftcs_pass_frozen(const FhnParameters& p, double dt, double r, const double* v, double* vo, Index begin,
                     Index end, bool ends, Index n, double wf) {
    return ftcs_pass_body<true>(p, dt, r, v, nullptr, vo, nullptr, begin, end, ends, n, wf);
}

MYOSCALE_FHN_CLONES
int ftcs_pass_active(const FhnParameters& p, double dt, double r, const double* v, const double* w, double* vo,
                     double* wo, Index begin, Index end, bool ends, Index n) {
    return ftcs_pass_body<false>(p, dt, r, v, w, vo, wo, begin, end, ends, n, 0.0);
}

Index first_non_finite(const double* v, Index n) {
    for (Index m = 0; m < n; ++m)
        if (!std::isfinite(v[m])) return m;
    return -1;
}

void check_line(Index n, const char* who) {
    if (n < 2) throw InputError(std::string(who) + ": a cable needs at least 2 nodes, got " + std::to_string(n));
}

}  // namespace

Index fhn_ftcs_step(const FhnParameters& p, double dt, double dx, const double* v, const double* w,
                    double* v_out, double* w_out, Index n, const double* w_frozen, Index source_node,
                    double source) {
    check_line(n, "fhn_ftcs_step");
    const double r = p.c1 / (dx * dx);
    const int bad = w_frozen ? ftcs_pass_frozen(p, dt, r, v, v_out, 1, n - 1, true, n, *w_frozen)
                             : ftcs_pass_active(p, dt, r, v, w, v_out, w_out, 1, n - 1, true, n);
    if (source_node >= 0 && source_node < n) v_out[source_node] += dt * source;
    if (bad || (source_node >= 0 && source_node < n && !is_finite_fast(v_out[source_node])))
        return first_non_finite(v_out, n);
    return -1;
}

Index fhn_ftcs_interior(const FhnParameters& p, double dt, double dx, const double* v, const double* w,
                        double* v_out, double* w_out, Index begin, Index end, const double* w_frozen) {
    if (begin < 1 || end < begin)
        throw InputError("fhn_ftcs_interior: need 1 <= begin <= end (nodes begin-1 .. end must exist), got [" +
                         std::to_string(begin) + ", " + std::to_string(end) + ")");
    const double r = p.c1 / (dx * dx);
    const int bad = w_frozen ? ftcs_pass_frozen(p, dt, r, v, v_out, begin, end, false, 0, *w_frozen)
                             : ftcs_pass_active(p, dt, r, v, w, v_out, w_out, begin, end, false, 0);
    if (!bad) return -1;
    for (Index m = begin; m < end; ++m)
        if (!std::isfinite(v_out[m])) return m;
    return -1;
}

int fhn_pc_step(const FhnParameters& p, double dt, double dx, const TridiagonalFactor& heat, double* v,
                double* w, Index n, const double* w_frozen, Index source_node, double source,
                const ImplicitSettings& s, double* work) {
    check_line(n, "fhn_pc_step");
    if (heat.size() != n) throw InputError("fhn_pc_step: heat solver size does not match the cable");
    double* vn = work;           // V^n
    double* wn = work + n;       // W^n
    double* vk = work + 2 * n;   // current iterate V^(k)
    double* rhs = work + 3 * n;  // next iterate V^(k+1)
    const bool frozen = w_frozen != nullptr;
    std::copy(v, v + n, vn);
    if (!frozen) std::copy(w, w + n, wn);
    // Predictor: one explicit FTCS step (V^(0), W^(0)).
    fhn_ftcs_step(p, dt, dx, vn, frozen ? nullptr : wn, vk, frozen ? nullptr : w, n, w_frozen, source_node,
                  source);
    const double wf = frozen ? *w_frozen : 0.0;
    for (int it = 1; it <= s.max_iterations; ++it) {
        double dw = 0.0;
        for (Index m = 0; m < n; ++m) {
            const double wk = frozen ? wf : w[m];
            rhs[m] = vn[m] + dt * fhn_reaction(p, vk[m], wk);
            if (!frozen) {
                const double wnew = wn[m] + dt * fhn_recovery(p, vk[m], wk);
                dw = std::max(dw, std::abs(wnew - wk));
                w[m] = wnew;
            }
        }
        if (source_node >= 0 && source_node < n) rhs[source_node] += dt * source;
        heat.solve(rhs);
        double dv = 0.0;
        for (Index m = 0; m < n; ++m) dv = std::max(dv, std::abs(rhs[m] - vk[m]));
        std::copy(rhs, rhs + n, vk);
        if (!(std::isfinite(dv) && std::isfinite(dw)))
            throw SolverError("predictor-corrector: the corrector iteration diverged (non-finite iterate) at "
                              "iteration " + std::to_string(it) + "; reduce dt = " + format_number(dt));
        if (std::max(dv, dw) < s.tol) {
            std::copy(vk, vk + n, v);
            return it;
        }
    }
    throw SolverError("predictor-corrector: the corrector did not converge to tol = " + format_number(s.tol) +
                      " in " + std::to_string(s.max_iterations) + " iterations; reduce dt = " +
                      format_number(dt));
}

int fhn_btcs_newton_step(const FhnParameters& p, double dt, double dx, double* v, double* w, Index n,
                         const double* w_frozen, Index source_node, double source, const ImplicitSettings& s,
                         double* work) {
    check_line(n, "fhn_btcs_newton_step");
    double* vn = work;
    double* sub = work + n;
    double* diag = work + 2 * n;
    double* sup = work + 3 * n;
    double* rhs = work + 4 * n;
    double* sweep = work + 5 * n;
    const bool frozen = w_frozen != nullptr;
    const double r = p.c1 / (dx * dx);
    const double mu = dt * r;
    std::copy(v, v + n, vn);
    for (Index m = 0; m < n; ++m) {
        sub[m] = m == n - 1 ? -2.0 * mu : -mu;
        sup[m] = m == 0 ? -2.0 * mu : -mu;
    }
    for (int it = 1; it <= s.max_iterations; ++it) {
        // Residual R(V) and Jacobian I - dt c1 Lap_N - dt diag f'(V) at the current iterate (in v).
        for (Index m = 0; m < n; ++m) {
            const double wm = frozen ? *w_frozen : w[m];  // W^n: W is updated after V
            const double src = m == source_node ? source : 0.0;
            rhs[m] = -(v[m] - vn[m] - dt * (neumann_laplacian(v, m, n, r) + fhn_reaction(p, v[m], wm) + src));
            diag[m] = 1.0 + 2.0 * mu - dt * fhn_reaction_dv(p, v[m]);
        }
        thomas_solve(n, sub, diag, sup, rhs, rhs, sweep);
        double dv = 0.0;
        for (Index m = 0; m < n; ++m) {
            v[m] += rhs[m];
            dv = std::max(dv, std::abs(rhs[m]));
        }
        if (!std::isfinite(dv))
            throw SolverError("BTCS-Newton: the Newton iteration diverged (non-finite update) at iteration " +
                              std::to_string(it) + "; reduce dt = " + format_number(dt));
        if (dv < s.tol) {
            if (!frozen) {
                const double k = dt / p.c5;
                for (Index m = 0; m < n; ++m) w[m] = (w[m] - k * (v[m] - p.a)) / (1.0 + k * p.b);
            }
            return it;
        }
    }
    throw SolverError("BTCS-Newton: no convergence to tol = " + format_number(s.tol) + " in " +
                      std::to_string(s.max_iterations) + " Newton iterations; reduce dt = " + format_number(dt) +
                      " or raise max_iterations");
}

// ---------------------------------------------------------------- driver

namespace {

/// The snapshot steps of the options, sorted and unique (InputError outside 0..N).
std::vector<Index> snapshot_steps_of(const CableOptions& o, Index N) {
    std::vector<Index> snaps;
    snaps.reserve(o.snapshot_times.size());
    for (double t : o.snapshot_times) {
        const Index s = step_count(t, o.dt, "snapshot_times");
        if (s > N)
            throw InputError("snapshot_times must lie in [0, t_end = " + format_number(o.t_end) + "], got " +
                             format_number(t));
        snaps.push_back(s);
    }
    std::sort(snaps.begin(), snaps.end());
    snaps.erase(std::unique(snaps.begin(), snaps.end()), snaps.end());
    return snaps;
}

}  // namespace

void validate(const FhnParameters& p, const CableOptions& o, Index n) {
    validate(p);
    require_positive("dx", o.dx);
    require_positive("dt", o.dt);
    require_at_least("number of nodes", n, 2);
    const Index N = step_count(o.t_end, o.dt, "t_end");
    step_count(o.stimulus_duration, o.dt, "stimulus_duration");
    require_finite("stimulus_current", o.stimulus_current);
    if (!(std::abs(o.stimulus_current) <= kMaxFhnStimulus))
        throw InputError("stimulus_current = " + format_number(o.stimulus_current) + " is outside [" +
                         format_number(-kMaxFhnStimulus) + ", " + format_number(kMaxFhnStimulus) +
                         "] (model units; the excited state is V ~ -2, a strong stimulus |Is| ~ 1e3)");
    if (o.frozen_w) require_finite("w_frozen", o.w_frozen);
    require_positive("tol", o.implicit.tol);
    require_at_least("max_iterations", o.implicit.max_iterations, 1);
    snapshot_steps_of(o, N);
    for (Index q : o.probe_nodes)
        if (q < 0 || q >= n)
            throw InputError("probe node " + std::to_string(q) + " is outside 0.." + std::to_string(n - 1));
    if (o.scheme == CableScheme::Ftcs && !o.allow_unstable) {
        const double fp = max_abs_reaction_derivative(p, o.bound_v_lo, o.bound_v_hi);
        const double bound = ftcs_stability_bound(p.c1, o.dx, fp);
        if (o.dt > bound)
            throw StabilityError(
                "FTCS time step dt = " + format_number(o.dt) +
                " exceeds the refined stability bound 2/(4 c1/dx^2 + max|f'|) = " + format_number(bound) +
                " (c1 = " + format_number(p.c1) + ", dx = " + format_number(o.dx) + ", max|f'| = " +
                format_number(fp) + " on V in [" + format_number(o.bound_v_lo) + ", " +
                format_number(o.bound_v_hi) + "]; heat-equation bound dx^2/(2 c1) = " +
                format_number(p.c1 > 0 ? heat_equation_dt(p.c1, o.dx) : INFINITY) + "); a stable choice is dt = " +
                format_number(0.99 * bound) +
                ", or use the predictor-corrector/BTCS scheme, or pass allow_unstable=True");
    }
}

double cable_memory_bytes(const CableOptions& o, Index n) {
    const double N = static_cast<double>(step_count(o.t_end, o.dt, "t_end"));
    const double nodes = static_cast<double>(n), probes = static_cast<double>(o.probe_nodes.size());
    const double snaps = static_cast<double>(o.snapshot_times.size());
    // v, w, v', w', the result's finals, 6 n of implicit work and the heat factor (4 n).
    const double state = 8.0 * nodes * (6.0 + (o.scheme == CableScheme::Ftcs ? 0.0 : 10.0));
    return state + 16.0 * (N + 1.0) * probes + 16.0 * snaps * nodes + 4.0 * N;
}

CableResult solve_cable(const FhnParameters& p, const CableOptions& o, const VectorXd& v0, const VectorXd& w0,
                        const ProgressFn& progress) {
    const Index n = v0.size();
    validate(p, o, n);
    if (!o.frozen_w && w0.size() != n)
        throw InputError("w0 must have one entry per node (" + std::to_string(n) + "), got " +
                         std::to_string(w0.size()));
    require_all_finite("v0", v0);
    if (!o.frozen_w) require_all_finite("w0", w0);
    require_memory("FHN cable run (" + std::to_string(n) + " nodes, " +
                       std::to_string(o.probe_nodes.size()) + " probes recorded every step)",
                   cable_memory_bytes(o, n));

    CableResult res;
    const Index N = res.n_steps = step_count(o.t_end, o.dt, "t_end");
    res.stimulus_steps = step_count(o.stimulus_duration, o.dt, "stimulus_duration");
    const double* wf = o.frozen_w ? &o.w_frozen : nullptr;
    const double src_value =
        o.stimulus_mode == StimulusMode::EndNode ? o.stimulus_current : 2.0 * p.c1 * o.stimulus_current / o.dx;

    VectorXd v = v0, vnext(n), w, wnext;
    if (o.frozen_w) {
        w = VectorXd::Constant(n, o.w_frozen);
    } else {
        w = w0;
        wnext.resize(n);
    }
    std::vector<double> work;
    if (o.scheme != CableScheme::Ftcs) work.assign(6 * n, 0.0);
    const TridiagonalFactor heat = o.scheme == CableScheme::PredictorCorrector
                                       ? neumann_heat_factor(n, p.c1 * o.dt / (o.dx * o.dx))
                                       : TridiagonalFactor();

    const std::vector<Index> snaps = snapshot_steps_of(o, N);
    const Index nprobe = static_cast<Index>(o.probe_nodes.size());
    res.probe_v.resize(N + 1, nprobe);
    res.probe_w.resize(N + 1, nprobe);
    res.snapshots_v.resize(static_cast<Index>(snaps.size()), n);
    res.snapshots_w.resize(static_cast<Index>(snaps.size()), n);
    res.iterations.assign(N, 0);
    size_t next_snap = 0;
    auto record = [&](Index step) {
        for (Index j = 0; j < nprobe; ++j) {
            res.probe_v(step, j) = v[o.probe_nodes[j]];
            res.probe_w(step, j) = w[o.probe_nodes[j]];
        }
        while (next_snap < snaps.size() && snaps[next_snap] == step) {
            res.snapshots_v.row(static_cast<Index>(next_snap)) = v.transpose();
            res.snapshots_w.row(static_cast<Index>(next_snap)) = w.transpose();
            res.snapshot_steps.push_back(step);
            ++next_snap;
        }
    };
    record(0);

    Index done = 0;
    for (Index step = 0; step < N; ++step) {
        if (interrupt_requested()) {
            clear_interrupt();
            res.interrupted = true;
            break;
        }
        const bool on = step < res.stimulus_steps;  // evaluated at t_n (§0)
        const Index sn = on ? 0 : -1;
        const double src = on ? src_value : 0.0;
        if (o.scheme == CableScheme::Ftcs) {
            const Index bad = fhn_ftcs_step(p, o.dt, o.dx, v.data(), o.frozen_w ? nullptr : w.data(), vnext.data(),
                                            o.frozen_w ? nullptr : wnext.data(), n, wf, sn, src);
            if (bad >= 0) {
                if (o.allow_unstable) {
                    res.diverged_at_step = step + 1;
                    break;
                }
                throw NumericalError("FTCS: V turned non-finite at step " + std::to_string(step + 1) + " (t = " +
                                     format_number((step + 1) * o.dt) + "), node " + std::to_string(bad) +
                                     " (x = " + format_number(bad * o.dx) + "); reduce dt = " +
                                     format_number(o.dt) + " or check the initial state and stimulus");
            }
            v.swap(vnext);
            if (!o.frozen_w) w.swap(wnext);
        } else {
            // The implicit steps converge to a finite state or throw SolverError.
            res.iterations[step] =
                o.scheme == CableScheme::PredictorCorrector
                    ? fhn_pc_step(p, o.dt, o.dx, heat, v.data(), o.frozen_w ? nullptr : w.data(), n, wf, sn, src,
                                  o.implicit, work.data())
                    : fhn_btcs_newton_step(p, o.dt, o.dx, v.data(), o.frozen_w ? nullptr : w.data(), n, wf, sn,
                                           src, o.implicit, work.data());
            const Index bad = first_non_finite(v.data(), n);
            if (bad >= 0)
                throw NumericalError("V turned non-finite at step " + std::to_string(step + 1) + ", node " +
                                     std::to_string(bad));
        }
        done = step + 1;
        record(done);
        if (progress && (done % 256 == 0) && !progress(static_cast<long>(done), static_cast<long>(N))) break;
    }
    res.steps_done = done;
    res.iterations.resize(done);
    res.probe_v.conservativeResize(done + 1, nprobe);
    res.probe_w.conservativeResize(done + 1, nprobe);
    res.snapshots_v.conservativeResize(static_cast<Index>(res.snapshot_steps.size()), n);
    res.snapshots_w.conservativeResize(static_cast<Index>(res.snapshot_steps.size()), n);
    res.v_final = v;
    res.w_final = w;
    return res;
}

FtcsAdvance fhn_ftcs_advance(const FhnParameters& p, double dt, double dx, double* v, double* w, Index n,
                             Index n_steps, const double* w_frozen, double* scratch_v, double* scratch_w) {
    validate(p);
    require_positive("dt", dt);
    require_positive("dx", dx);
    require_at_least("n_steps", n_steps, 0);
    check_line(n, "fhn_ftcs_advance");
    const bool frozen = w_frozen != nullptr;
    FtcsAdvance r;
    double *a = v, *b = scratch_v, *aw = frozen ? nullptr : w, *bw = frozen ? nullptr : scratch_w;
    for (Index s = 0; s < n_steps; ++s) {
        if (interrupt_requested()) {
            clear_interrupt();
            r.interrupted = true;
            break;
        }
        const Index bad = fhn_ftcs_step(p, dt, dx, a, aw, b, bw, n, w_frozen, -1, 0.0);
        if (bad >= 0) {
            r.bad_node = bad;
            break;
        }
        r.steps_done = s + 1;
        std::swap(a, b);
        std::swap(aw, bw);
    }
    if (a != v) {
        std::copy(a, a + n, v);
        if (!frozen) std::copy(aw, aw + n, w);
    }
    return r;
}

double front_position(const double* v, Index n, double dx, double level) {
    require_positive("dx", dx);
    std::vector<double> x(n);
    for (Index m = 0; m < n; ++m) x[m] = m * dx;
    CrossingOptions o;
    o.level = level;
    o.direction = CrossingDirection::Up;
    o.interpolate = true;
    const auto ev = detect_crossings(x.data(), v, n, o);
    return ev.empty() ? NAN : ev.back();
}

}  // namespace myoscale::excitation
