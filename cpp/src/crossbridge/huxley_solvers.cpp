// Huxley model: FTFS upwind (eq 4.5) and characteristic-line (eqs 4.6–4.9)
// solvers, SPEC.md §5.2; see crossbridge/huxley.hpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/crossbridge/huxley.hpp"

namespace myoscale::crossbridge {

namespace {

void validate_drive(const Drive& d, Index steps, bool constant_v_only) {
    if (d.v.empty()) throw InputError("v must have at least one entry");
    if (constant_v_only && d.v.size() != 1)
        throw InputError("the characteristic-line scheme needs a constant v (got " + std::to_string(d.v.size()) +
                         " samples); use the FTFS solver for a time-varying v");
    if (d.v.size() != 1 && static_cast<Index>(d.v.size()) != steps)
        throw InputError("v must be a constant or one sample per step (" + std::to_string(steps) + "), got " +
                         std::to_string(d.v.size()) + " samples");
    if (d.alpha.size() != 1 && static_cast<Index>(d.alpha.size()) != steps + 1)
        throw InputError("alpha must be a constant or one sample per time level (steps + 1 = " +
                         std::to_string(steps + 1) + "), got " + std::to_string(d.alpha.size()) + " samples");
    for (size_t i = 0; i < d.v.size(); ++i)
        if (!std::isfinite(d.v[i]))
            throw InputError("v has a non-finite entry at index " + std::to_string(i));
    for (size_t i = 0; i < d.alpha.size(); ++i)
        if (!(std::isfinite(d.alpha[i]) && d.alpha[i] >= 0.0 && d.alpha[i] <= 1.0))
            throw InputError("alpha must lie in [0, 1]; entry " + std::to_string(i) + " is " +
                             format_number(d.alpha[i]));
    if (!(std::isfinite(d.overlap) && d.overlap >= 0.0 && d.overlap <= 1.0))
        throw InputError("overlap p(l) must lie in [0, 1], got " + format_number(d.overlap));
}

void validate_steps(const StepOptions& o) {
    require_positive("dt", o.dt);
    require_at_least("steps", o.steps, 1);
    require_at_least("record_every", o.record_every, 0);
}

double max_abs_v(const Drive& d) {
    double m = 0.0;
    for (double v : d.v) m = std::max(m, std::abs(v));
    return m;
}

/// max b over the domain and over the α samples (b is linear in α).
double max_rate_over_run(const HuxleyParameters& p, const Drive& d, double x_min, double x_max) {
    const auto [lo, hi] = std::minmax_element(d.alpha.begin(), d.alpha.end());
    return std::max(max_total_rate(p, *lo, x_min, x_max), max_total_rate(p, *hi, x_min, x_max));
}

void check_bound(const char* scheme, const char* formula, double dt, double bound, bool allow) {
    if (dt > bound && !allow)
        throw StabilityError(std::string(scheme) + ": dt = " + format_number(dt) +
                             " exceeds the stability bound " + formula + " = " + format_number(bound) +
                             " (SPEC.md §5.2); reduce dt or pass allow_unstable=True to run it anyway");
}

enum class Stop { No, Interrupt, Progress };

/// Poll for an interrupt every few steps and report progress every 256
/// steps; anything but No: stop after the complete step `done`.
Stop stop_requested(Index done, Index total, const ProgressFn& progress) {
    if (done >= total) return Stop::No;
    if (done % 16 == 0 && interrupt_requested()) return Stop::Interrupt;
    if (progress && done % 256 == 0 && !progress(static_cast<long>(done), static_cast<long>(total)))
        return Stop::Progress;
    return Stop::No;
}

/// Per-level diagnostics, appended in time order.
struct Recorder {
    std::vector<double> t, max_abs, max_n, q0, q1, q2, force, stiffness;
    void reserve(Index levels) {
        for (auto* v : {&t, &max_abs, &max_n, &q0, &q1, &q2, &force, &stiffness})
            v->reserve(static_cast<size_t>(levels));
    }
    void push(double time, double mabs, double mx, const Moments& m, double alpha, double C) {
        t.push_back(time);
        max_abs.push_back(mabs);
        max_n.push_back(mx);
        q0.push_back(m.q0);
        q1.push_back(m.q1);
        q2.push_back(m.q2);
        force.push_back(C * alpha * m.q1);
        stiffness.push_back(C * m.q0);
    }
    static VectorXd vec(const std::vector<double>& v) {
        return Eigen::Map<const VectorXd>(v.data(), static_cast<Index>(v.size()));
    }
    void store(HuxleyRun& r) const {
        r.t = vec(t);
        r.max_abs_n = vec(max_abs);
        r.max_n = vec(max_n);
        r.q0 = vec(q0);
        r.q1 = vec(q1);
        r.q2 = vec(q2);
        r.force = vec(force);
        r.stiffness = vec(stiffness);
    }
};

/// Trapezoid weights times x^0, x^1, x^2 on a uniform grid.
struct MomentWeights {
    VectorXd w0, w1, w2;
    explicit MomentWeights(const VectorXd& x, double dx) : w0(x.size()), w1(x.size()), w2(x.size()) {
        for (Index i = 0; i < x.size(); ++i) {
            w0[i] = (i == 0 || i == x.size() - 1) ? 0.5 * dx : dx;
            w1[i] = w0[i] * x[i];
            w2[i] = w1[i] * x[i];
        }
    }
};

/// Max |n|, max n and moments of one state. finite = false if any entry (or a
/// moment) is not finite: the weights are > 0, so a NaN or Inf entry makes Q0
/// non-finite, and one test per level replaces one per node.
struct LevelStats {
    double max_abs = 0.0, max_n = 0.0;
    Moments m;
    bool finite = true;
};
LevelStats level_stats(const double* n, Index size, const MomentWeights& w) {
    // Four independent accumulators per quantity break the add-latency chains
    // and let the compiler pair them into SIMD lanes (no -ffast-math needed).
    constexpr int L = 4;
    const double* w0 = w.w0.data();
    const double* w1 = w.w1.data();
    const double* w2 = w.w2.data();
    double q0[L] = {}, q1[L] = {}, q2[L] = {}, ma[L] = {}, mx[L];
    for (int k = 0; k < L; ++k) mx[k] = -std::numeric_limits<double>::infinity();
    auto add = [&](int k, Index i) {
        const double v = n[i], a = std::fabs(v);
        q0[k] += w0[i] * v;
        q1[k] += w1[i] * v;
        q2[k] += w2[i] * v;
        ma[k] = a > ma[k] ? a : ma[k];
        mx[k] = v > mx[k] ? v : mx[k];
    };
    Index i = 0;
    for (; i + L <= size; i += L)
        for (int k = 0; k < L; ++k) add(k, i + k);
    for (int k = 0; i < size; ++i, ++k) add(k, i);
    LevelStats s;
    s.m = {(q0[0] + q0[1]) + (q0[2] + q0[3]), (q1[0] + q1[1]) + (q1[2] + q1[3]),
           (q2[0] + q2[1]) + (q2[2] + q2[3])};
    s.max_abs = std::max(std::max(ma[0], ma[1]), std::max(ma[2], ma[3]));
    s.max_n = std::max(std::max(mx[0], mx[1]), std::max(mx[2], mx[3]));
    s.finite = std::isfinite(s.m.q0) && std::isfinite(s.m.q1) && std::isfinite(s.m.q2) &&
               std::isfinite(s.max_abs);
    return s;
}

/// One FTFS step (eq 4.5) from n to out; the upwind side follows the sign of v.
/// The buffers never alias (double buffering), hence __restrict.
void ftfs_step(const double* __restrict n, double* __restrict out, Index M, const double* __restrict F,
               const double* __restrict G, double v, double dt, double dx, double alpha_overlap, double c) {
    const double nu = std::abs(v) * dt / dx;
    const double ka = dt * alpha_overlap, kc = dt * c;
    if (v > 0.0) {  // information from the right: inflow n = 0 at x_max
        for (Index m = 0; m < M - 1; ++m)
            out[m] = n[m] + nu * (n[m + 1] - n[m]) + (ka * F[m] - (kc * F[m] + dt * G[m]) * n[m]);
        out[M - 1] = 0.0;
    } else if (v < 0.0) {  // lengthening: inflow n = 0 at x_min
        out[0] = 0.0;
        for (Index m = 1; m < M; ++m)
            out[m] = n[m] + nu * (n[m - 1] - n[m]) + (ka * F[m] - (kc * F[m] + dt * G[m]) * n[m]);
    } else {  // isometric: node-wise forward Euler
        for (Index m = 0; m < M; ++m) out[m] = n[m] + (ka * F[m] - (kc * F[m] + dt * G[m]) * n[m]);
    }
}

}  // namespace

HuxleyRun solve_ftfs(const HuxleyParameters& p, const UniformGrid& grid, const Drive& drive,
                     const StepOptions& opt, const VectorXd& n0, const ProgressFn& progress) {
    validate(p);
    validate_steps(opt);
    validate_drive(drive, opt.steps, false);
    const Index M = grid.size();
    if (n0.size() != M)
        throw InputError("n0 must have one value per node (" + std::to_string(M) + "), got " +
                         std::to_string(n0.size()));
    require_all_finite("n0", n0);
    const double n_snapshots = opt.record_every > 0 ? static_cast<double>(opt.steps / opt.record_every + 1) : 0.0;
    require_memory("FTFS history of " + std::to_string(opt.steps) + " steps on " + std::to_string(M) + " nodes",
                   huxley_run_bytes(opt.steps + 1, n_snapshots * static_cast<double>(M), 6.0 * static_cast<double>(M)));

    HuxleyRun run;
    run.x = grid_nodes(grid);
    const double x_min = run.x[0], x_max = run.x[M - 1];
    run.stability_bound =
        ftfs_stability_bound(grid.dx, max_abs_v(drive), max_rate_over_run(p, drive, x_min, x_max));
    run.above_bound = opt.dt > run.stability_bound;
    check_bound("FTFS", "2/(2|v|/dx + max(f+g))", opt.dt, run.stability_bound, opt.allow_unstable);

    // F = f + g′ and G = f′ + g on the nodes, once: the coupling only scales them.
    VectorXd F(M), G(M);
    for (Index m = 0; m < M; ++m) {
        F[m] = huxley_f(run.x[m], p) + p.g_prime;
        G[m] = p.f_prime + huxley_g(run.x[m], p);
    }
    const MomentWeights w(run.x, grid.dx);
    const bool strong = p.coupling == Coupling::Strong;
    VectorXd a = n0, b(M);
    std::vector<double> snaps;
    std::vector<double> snap_t;
    Recorder rec;
    rec.reserve(opt.steps + 1);
    auto record = [&](Index level, const double* state, const LevelStats& s) {
        const double t = static_cast<double>(level) * opt.dt;
        rec.push(t, s.max_abs, s.max_n, s.m, drive.alpha_at(level), p.huxley_C);
        if (opt.record_every > 0 && level % opt.record_every == 0) {
            snaps.insert(snaps.end(), state, state + M);
            snap_t.push_back(t);
        }
    };
    record(0, a.data(), level_stats(a.data(), M, w));

    double* cur = a.data();
    double* nxt = b.data();
    run.steps_requested = opt.steps;
    for (Index j = 0; j < opt.steps; ++j) {
        const double al = drive.alpha_at(j);
        ftfs_step(cur, nxt, M, F.data(), G.data(), drive.v_at(j), opt.dt, grid.dx, al * drive.overlap,
                  strong ? al : 1.0);
        const LevelStats s = level_stats(nxt, M, w);
        if (!s.finite) {  // keep the last finite state; never hand out NaNs
            run.diverged = true;
            run.diverged_at_step = j + 1;
            break;
        }
        std::swap(cur, nxt);
        run.steps_done = j + 1;
        record(j + 1, cur, s);
        const Stop stop = stop_requested(j + 1, opt.steps, progress);
        if (stop != Stop::No) {
            run.interrupted = stop == Stop::Interrupt;
            break;
        }
    }
    run.n = Eigen::Map<const VectorXd>(cur, M);
    rec.store(run);
    const Index K = static_cast<Index>(snap_t.size());
    run.snapshots = Eigen::Map<const RowMatrixXd>(snaps.data(), K, M);
    run.snapshot_t = Recorder::vec(snap_t);
    return run;
}

namespace {

/// Feet whose positions lie in each rate region at one level. Positions are
/// increasing in m, so each region is one contiguous range [begin, end).
struct RegionRanges {
    Index inside_begin, inside_end;  ///< x_min <= x <= x_max
    Index zero, above_r;             ///< first x >= 0, first x > r
};
RegionRanges region_ranges(const VectorXd& pos, double x_min, double x_max, double r) {
    const double* b = pos.data();
    const double* e = b + pos.size();
    auto first = [&](auto pred) { return static_cast<Index>(std::partition_point(b, e, pred) - b); };
    return {first([&](double y) { return y < x_min; }), first([&](double y) { return y <= x_max; }),
            first([&](double y) { return y < 0.0; }), first([&](double y) { return y <= r; })};
}

/// Trapezoid moments, max |n| and max n over increasing positions x[0..k).
LevelStats trapezoid_stats(const double* x, const double* n, Index k) {
    LevelStats s;
    s.max_n = -std::numeric_limits<double>::infinity();
    if (k <= 0) return s;
    double q0 = 0.0, q1 = 0.0, q2 = 0.0, ma = 0.0, mx = -std::numeric_limits<double>::infinity();
    for (Index i = 0; i < k; ++i) {
        // Trapezoid weight of node i: half the span of its neighbours.
        const double w = 0.5 * (x[std::min(i + 1, k - 1)] - x[std::max<Index>(i - 1, 0)]);
        const double v = n[i], a = std::fabs(v), wv = w * v;
        q0 += wv;
        q1 += wv * x[i];
        q2 += wv * x[i] * x[i];
        ma = a > ma ? a : ma;
        mx = v > mx ? v : mx;
    }
    s.m = {q0, q1, q2};
    s.max_abs = ma;
    s.max_n = mx;
    // Non-finite entries make max|n| (Inf) or the moments (NaN) non-finite.
    s.finite = std::isfinite(q0) && std::isfinite(q1) && std::isfinite(q2) && std::isfinite(ma) &&
               !std::isnan(mx);
    return s;
}

/// One explicit step of Z' = a − b Z over feet [begin, end) whose positions
/// y = pos lie in one rate region, with a = a0 + a1 y, b = b0 + b1 y there.
void characteristic_segment(const double* __restrict pos, const double* __restrict z, double* __restrict out,
                            Index begin, Index end, double dt, double a0, double a1, double b0, double b1) {
    for (Index m = begin; m < end; ++m) {
        const double y = pos[m];
        out[m] = z[m] + dt * ((a0 + a1 * y) - (b0 + b1 * y) * z[m]);
    }
}

}  // namespace

HuxleyRun solve_characteristic(const HuxleyParameters& p, const UniformGrid& grid, const Drive& drive,
                               const StepOptions& opt, const ProgressFn& progress) {
    validate(p);
    validate_steps(opt);
    validate_drive(drive, opt.steps, true);
    const double v = drive.v[0];
    const double dx = grid.dx, dt = opt.dt;
    const double x_min = grid.x(0), x_max = grid.x(grid.size() - 1);

    HuxleyRun run;
    run.stability_bound = characteristic_stability_bound(max_rate_over_run(p, drive, x_min, x_max));
    run.above_bound = dt > run.stability_bound;
    check_bound("characteristic line", "2/max(f+g)", dt, run.stability_bound, opt.allow_unstable);

    // Feet x0_m = x_lo + (m + 1/4) dx up to x_hi (§5.2): the 1/4 offset keeps
    // every position off the multiples of dx/2, hence off the rate jumps.
    const double vT = v * (static_cast<double>(opt.steps) * dt);
    const double x_lo = x_min + std::min(0.0, vT), x_hi = x_max + std::max(0.0, vT);
    const double feet = std::floor((x_hi - x_lo) / dx - 0.25) + 1.0;
    if (!(feet >= 2.0)) throw InputError("characteristic line: fewer than two feet; reduce dx");
    require_memory("characteristic-line run of " + std::to_string(opt.steps) + " steps on " + format_number(feet) +
                       " feet",
                   huxley_run_bytes(opt.steps + 1, 0.0, 6.0 * feet));
    const Index n_feet = static_cast<Index>(feet);
    VectorXd x0(n_feet);
    for (Index m = 0; m < n_feet; ++m) x0[m] = x_lo + (static_cast<double>(m) + 0.25) * dx;

    VectorXd Z = VectorXd::Zero(n_feet), Znew(n_feet), pos(n_feet);
    auto positions = [&](Index j) {
        const double shift = v * (static_cast<double>(j) * dt);  // from the integer j, not accumulated
        for (Index m = 0; m < n_feet; ++m) pos[m] = x0[m] - shift;
    };
    const bool strong = p.coupling == Coupling::Strong;
    const bool linear_g3 = p.g3_form == G3Form::Linear;
    const double inv_r = 1.0 / p.r;
    Recorder rec;
    rec.reserve(opt.steps + 1);
    auto record = [&](Index level, const LevelStats& s) {
        rec.push(static_cast<double>(level) * dt, s.max_abs, s.max_n, s.m, drive.alpha_at(level), p.huxley_C);
    };
    auto stats = [&](const RegionRanges& rr, const VectorXd& state) {
        const Index k = std::max<Index>(0, rr.inside_end - rr.inside_begin);
        return trapezoid_stats(pos.data() + rr.inside_begin, state.data() + rr.inside_begin, k);
    };
    positions(0);
    RegionRanges rr = region_ranges(pos, x_min, x_max, p.r);
    record(0, stats(rr, Z));
    run.steps_requested = opt.steps;
    for (Index j = 0; j < opt.steps; ++j) {
        // Source a − b Z per region (header comment of huxley.hpp), affine in y:
        //   F = f + g′, G = f′ + g, a = α p F, b = c F + G.
        const double al = drive.alpha_at(j), ap = al * drive.overlap, c = strong ? al : 1.0;
        const double gp = p.g_prime, fp = p.f_prime;
        const Index lo = rr.inside_begin, hi = std::max(rr.inside_begin, rr.inside_end);
        const Index z0 = std::clamp(rr.zero, lo, hi), zr = std::clamp(rr.above_r, lo, hi);
        // Outside the domain Z is 0 (not yet entered) or frozen (left): copy.
        std::copy(Z.data(), Z.data() + lo, Znew.data());
        std::copy(Z.data() + hi, Z.data() + n_feet, Znew.data() + hi);
        // x < 0: f = 0, g = g2.
        characteristic_segment(pos.data(), Z.data(), Znew.data(), lo, z0, dt, ap * gp, 0.0, c * gp + fp + p.g2, 0.0);
        // 0 <= x <= r: f = f1 x/r, g = g1 x/r.
        characteristic_segment(pos.data(), Z.data(), Znew.data(), z0, zr, dt, ap * gp, ap * p.f1 * inv_r,
                               c * gp + fp, (c * p.f1 + p.g1) * inv_r);
        // x > r: f = 0; g = g1 x/r + g3 (x/r − 1) (linear) or g3 x/r (proportional).
        if (linear_g3)
            characteristic_segment(pos.data(), Z.data(), Znew.data(), zr, hi, dt, ap * gp, 0.0,
                                   c * gp + fp - p.g3, (p.g1 + p.g3) * inv_r);
        else
            characteristic_segment(pos.data(), Z.data(), Znew.data(), zr, hi, dt, ap * gp, 0.0, c * gp + fp,
                                   p.g3 * inv_r);
        positions(j + 1);
        const RegionRanges next = region_ranges(pos, x_min, x_max, p.r);
        const LevelStats s = stats(next, Znew);
        if (!s.finite) {  // keep the last finite state; never hand out NaNs
            run.diverged = true;
            run.diverged_at_step = j + 1;
            positions(j);
            break;
        }
        Z.swap(Znew);
        rr = next;
        run.steps_done = j + 1;
        record(j + 1, s);
        const Stop stop = stop_requested(j + 1, opt.steps, progress);
        if (stop != Stop::No) {
            run.interrupted = stop == Stop::Interrupt;
            break;
        }
    }
    // Output at the last finite level: positions inside the domain.
    const Index count = std::max<Index>(0, rr.inside_end - rr.inside_begin);
    run.x = pos.segment(rr.inside_begin, count);
    run.n = Z.segment(rr.inside_begin, count);
    rec.store(run);
    run.snapshots = RowMatrixXd(0, count);
    run.snapshot_t = VectorXd(0);
    return run;
}

double huxley_run_bytes(Index levels, double snapshot_values, double work) {
    // Eight per-level arrays, held twice (the recorder and the result), the
    // snapshots twice (collected, then as a matrix), and the working state.
    return 2.0 * 64.0 * static_cast<double>(levels) + 2.0 * 8.0 * snapshot_values + 8.0 * work;
}

}  // namespace myoscale::crossbridge
