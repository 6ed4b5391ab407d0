// Reaction-only FitzHugh-Nagumo (no diffusion) with Dormand-Prince 5(4), and
// the firing-threshold bisection of the phase-plane study (SPEC.md §1.3
// "Reaction-only threshold", §4.4, eq 4.54; FHN-PP).
#include <algorithm>
#include <cmath>
#include <string>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"

namespace myoscale::excitation {

namespace {

struct Rhs {
    const FhnParameters& p;
    void operator()(const double y[2], double dy[2]) const {
        dy[0] = fhn_reaction(p, y[0], y[1]);
        dy[1] = fhn_recovery(p, y[0], y[1]);
    }
};

void validate(const OdeSettings& s) {
    require_positive("rtol", s.rtol);
    require_positive("atol", s.atol);
    require_positive("max_step", s.max_step);
    require_positive("first_step", s.first_step);
    if (s.max_steps < 1) throw InputError("max_steps must be >= 1");
}

}  // namespace

double reaction_memory_bytes(double t_end, const OdeSettings& s) {
    return 24.0 * (t_end / s.max_step + 1.0);
}

ReactionTrajectory fhn_reaction_only(const FhnParameters& p, double v0, double w0, double t_end,
                                     const OdeSettings& s) {
    validate(p);
    validate(s);
    require_finite("v0", v0);
    require_finite("w0", w0);
    require_positive("t_end", t_end);
    require_memory("FHN reaction-only trajectory to t_end = " + format_number(t_end) + " (at least t_end/max_step steps)",
                   reaction_memory_bytes(t_end, s));
    // Dormand-Prince 5(4) tableau (FSAL); b = 5th-order weights, e = b - b*.
    static const double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
    static const double a21 = 1.0 / 5;
    static const double a31 = 3.0 / 40, a32 = 9.0 / 40;
    static const double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
    static const double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561, a54 = -212.0 / 729;
    static const double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247, a64 = 49.0 / 176,
                        a65 = -5103.0 / 18656;
    static const double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84;
    static const double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200,
                        e6 = 22.0 / 525, e7 = -1.0 / 40;
    (void)c2; (void)c3; (void)c4; (void)c5;  // autonomous system: the nodes are not needed

    const Rhs f{p};
    ReactionTrajectory tr;
    double y[2] = {v0, w0}, k1[2], k2[2], k3[2], k4[2], k5[2], k6[2], k7[2], yt[2], yn[2];
    double t = 0.0, h = std::min(s.first_step, s.max_step);
    tr.t.push_back(t);
    tr.v.push_back(y[0]);
    tr.w.push_back(y[1]);
    tr.min_v = y[0];
    f(y, k1);
    for (long step = 0; t < t_end; ++step) {
        if (interrupt_requested()) {
            clear_interrupt();
            tr.interrupted = true;
            break;
        }
        if (step >= s.max_steps)
            throw SolverError("reaction-only FHN: exceeded max_steps = " + std::to_string(s.max_steps));
        h = std::min({h, s.max_step, t_end - t});
        for (int i = 0; i < 2; ++i) yt[i] = y[i] + h * a21 * k1[i];
        f(yt, k2);
        for (int i = 0; i < 2; ++i) yt[i] = y[i] + h * (a31 * k1[i] + a32 * k2[i]);
        f(yt, k3);
        for (int i = 0; i < 2; ++i) yt[i] = y[i] + h * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
        f(yt, k4);
        for (int i = 0; i < 2; ++i) yt[i] = y[i] + h * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
        f(yt, k5);
        for (int i = 0; i < 2; ++i)
            yt[i] = y[i] + h * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
        f(yt, k6);
        for (int i = 0; i < 2; ++i) yn[i] = y[i] + h * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]);
        f(yn, k7);
        double err = 0.0;
        for (int i = 0; i < 2; ++i) {
            const double ei = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]);
            const double sc = s.atol + s.rtol * std::max(std::abs(y[i]), std::abs(yn[i]));
            err = std::max(err, std::abs(ei) / sc);
        }
        if (!std::isfinite(err))
            throw NumericalError("reaction-only FHN: the state turned non-finite at t = " + format_number(t));
        if (err <= 1.0) {  // accept
            t += h;
            y[0] = yn[0];
            y[1] = yn[1];
            k1[0] = k7[0];
            k1[1] = k7[1];
            tr.t.push_back(t);
            tr.v.push_back(y[0]);
            tr.w.push_back(y[1]);
            tr.min_v = std::min(tr.min_v, y[0]);
        } else {
            ++tr.rejected;
        }
        // Standard controller: h *= 0.9 err^(-1/5), limited to [0.2, 5].
        const double fac = err == 0.0 ? 5.0 : std::clamp(0.9 * std::pow(err, -0.2), 0.2, 5.0);
        h *= fac;
        if (h < 1e-14 * std::max(1.0, t))
            throw SolverError("reaction-only FHN: step size underflow at t = " + format_number(t));
    }
    return tr;
}

double fhn_firing_threshold(const FhnParameters& p, double w0, double v_fires, double v_silent, double t_end,
                            double tol, double fire_level, const OdeSettings& s) {
    require_finite("v_fires", v_fires);
    require_finite("v_silent", v_silent);
    require_positive("tol", tol);
    require_finite("fire_level", fire_level);
    auto fires = [&](double v) {
        const ReactionTrajectory tr = fhn_reaction_only(p, v, w0, t_end, s);
        if (tr.interrupted) throw Interrupted("interrupted during the FHN firing-threshold bisection");
        return tr.min_v < fire_level;
    };
    if (!fires(v_fires))
        throw InputError("firing_threshold: the bracket end v_fires = " + format_number(v_fires) + " does not fire");
    if (fires(v_silent))
        throw InputError("firing_threshold: the bracket end v_silent = " + format_number(v_silent) + " fires");
    double lo = v_fires, hi = v_silent;  // lo fires, hi does not (either order)
    while (std::abs(hi - lo) > tol) {
        const double mid = 0.5 * (lo + hi);
        (fires(mid) ? lo : hi) = mid;
    }
    return 0.5 * (lo + hi);
}

}  // namespace myoscale::excitation
