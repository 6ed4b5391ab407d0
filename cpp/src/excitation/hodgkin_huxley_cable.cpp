// Hodgkin-Huxley cable run: time loop, stimulus schedule, probes, snapshots,
// peak and arrival times (SPEC.md §0, §1.2; HH-1, HH-2).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "myoscale/core/crossings.hpp"
#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/hodgkin_huxley.hpp"

namespace myoscale::excitation {

namespace {

std::vector<Index> nodes_of(const std::vector<double>& xs, double dx, double length, const char* what) {
    std::vector<Index> out;
    out.reserve(xs.size());
    for (double x : xs) out.push_back(nearest_node(x, dx, length, what));
    return out;
}

}  // namespace

void validate(const HhCableOptions& o) {
    require_positive("length", o.length);
    require_positive("dx", o.dx);
    require_positive("dt", o.dt);
    require_positive("t_end", o.t_end);
    require_finite("stimulus_current", o.stimulus_current);
    if (!(std::abs(o.stimulus_current) <= kMaxHhStimulus))
        throw InputError("stimulus_current = " + format_number(o.stimulus_current) + " uA is outside [" +
                         format_number(-kMaxHhStimulus) + ", " + format_number(kMaxHhStimulus) +
                         "] uA (100 times HH-1's 10 uA; beyond it the membrane would break down)");
    require_nonnegative("stimulus_duration", o.stimulus_duration);
    require_positive("tol", o.iteration.tol);
    if (o.iteration.max_iterations < 1)
        throw InputError("max_iterations must be >= 1, got " + std::to_string(o.iteration.max_iterations));
    require_finite("arrival_level", o.arrival_level);
    if (!(o.length / o.dx < kMaxStepCount))
        throw InputError("length/dx = " + format_number(o.length / o.dx) + " nodes is more than any cable can have");
    const double M = std::round(o.length / o.dx);
    if (M < 1.0 || std::abs(M * o.dx - o.length) > 1e-6 * o.dx)
        throw InputError("length (" + format_number(o.length) + " cm) must be a positive integer multiple of dx (" +
                         format_number(o.dx) + " cm)");
    if (step_count(o.t_end, o.dt, "t_end") < 1)
        throw InputError("t_end (" + format_number(o.t_end) + " ms) must be at least dt/2 (dt = " +
                         format_number(o.dt) + " ms): no time step to take");
    step_count(o.stimulus_duration, o.dt, "stimulus_duration");
    for (double t : o.snapshot_times)
        if (!(std::isfinite(t) && t >= 0.0 && t <= o.t_end))
            throw InputError("snapshot_times must lie in [0, t_end = " + format_number(o.t_end) + "], got " +
                             format_number(t));
}

double cable_memory_bytes(const HhCableOptions& o) {
    const double nodes = std::round(o.length / o.dx) + 1.0;
    const double N = static_cast<double>(step_count(o.t_end, o.dt, "t_end"));
    const double P = static_cast<double>(o.probe_x.size()), S = static_cast<double>(o.snapshot_times.size());
    // Per node: x, state (4), final copy (4), workspace (9), peak; per level: t, probes; per step: iterations.
    return 8.0 * nodes * (19.0 + S) + 8.0 * (N + 1.0) * (1.0 + P) + 4.0 * N;
}

Index nearest_node(double x, double dx, double length, const char* what) {
    if (!(std::isfinite(x) && x >= 0.0 && x <= length))
        throw InputError(std::string(what) + " must lie in [0, length = " + format_number(length) + "] cm, got " +
                         format_number(x));
    return static_cast<Index>(std::llround(x / dx));
}

HhCableResult solve_cable(const HhParameters& p, const HhCableOptions& opt, const ProgressFn& progress) {
    validate(p);
    validate(opt);
    require_memory("Hodgkin-Huxley cable run (length/dx = " + format_number(opt.length / opt.dx) +
                       ", t_end/dt = " + format_number(opt.t_end / opt.dt) + ")",
                   cable_memory_bytes(opt));
    const Index M = static_cast<Index>(std::llround(opt.length / opt.dx));
    const Index nodes = M + 1;
    const long N = step_count(opt.t_end, opt.dt, "t_end");
    const long n_stim = step_count(opt.stimulus_duration, opt.dt, "stimulus_duration");  // on for steps n < round(Ts/dt)

    HhCableResult r;
    r.steps_requested = N;
    r.x.resize(nodes);
    for (Index i = 0; i < nodes; ++i) r.x[i] = static_cast<double>(i) * opt.dx;
    r.probe_nodes = nodes_of(opt.probe_x, opt.dx, opt.length, "probe position");
    r.arrival_nodes = nodes_of(opt.arrival_x, opt.dx, opt.length, "arrival position");
    const Index P = static_cast<Index>(r.probe_nodes.size());
    const Index A = static_cast<Index>(r.arrival_nodes.size());
    for (double t : opt.snapshot_times) r.snapshot_steps.push_back(step_count(t, opt.dt, "snapshot_times"));
    r.snapshots = RowMatrixXd::Constant(static_cast<Index>(r.snapshot_steps.size()), nodes,
                                        std::numeric_limits<double>::quiet_NaN());
    r.probe_V.resize(N + 1, P);
    r.iterations.reserve(static_cast<size_t>(N));

    // Arrival: first V >= level, linearly interpolated between the bracketing
    // time levels (SPEC.md §1.2 HH-1), one event per node.
    CrossingOptions co;
    co.level = opt.arrival_level;
    co.direction = CrossingDirection::Up;
    co.interpolate = true;
    co.max_events = 1;
    CrossingDetector detector(A, co);
    std::vector<double> V_arrival(static_cast<size_t>(A));

    HhCableState s = resting_state(nodes);
    r.peak_per_node = s.V;
    StepWorkspace w;
    w.resize(nodes);

    auto record = [&](long level) {
        const double* V = s.V.data();
        for (Index j = 0; j < P; ++j) r.probe_V(level, j) = V[r.probe_nodes[j]];
        for (size_t k = 0; k < r.snapshot_steps.size(); ++k)
            if (r.snapshot_steps[k] == level) r.snapshots.row(static_cast<Index>(k)) = s.V.transpose();
        double* peak = r.peak_per_node.data();
        for (Index i = 0; i < nodes; ++i) peak[i] = std::max(peak[i], V[i]);
        for (Index j = 0; j < A; ++j) V_arrival[j] = V[r.arrival_nodes[j]];
        detector.update(static_cast<double>(level) * opt.dt, V_arrival.data());
    };

    const bool cn = opt.scheme == HhScheme::CrankNicolson;
    record(0);
    if (cn) advance_gates_exactly(s, 0.5 * opt.dt);  // y^{1/2}: the gates live at the half steps
    long done = 0;
    for (long j = 0; j < N; ++j) {
        if (interrupt_requested()) {
            clear_interrupt();
            r.interrupted = true;
            break;
        }
        const double Is = j < n_stim ? opt.stimulus_current : 0.0;  // evaluated at t_j (SPEC.md §0)
        if (cn) {
            cable_step_cn(s, p, opt.dx, opt.dt, Is, w, j);
            r.iterations.push_back(1);
        } else {
            r.iterations.push_back(cable_step(s, p, opt.dx, opt.dt, Is, opt.iteration, w, j));
        }
        done = j + 1;
        record(done);
        if (progress && (done % 256 == 0 || done == N) && !progress(done, N)) break;
    }
    if (cn) advance_gates_exactly(s, -0.5 * opt.dt);  // back from t_{done+1/2} to t_done
    r.steps_done = done;
    if (done < N) r.probe_V.conservativeResize(done + 1, P);
    r.t.resize(done + 1);
    for (long n = 0; n <= done; ++n) r.t[n] = static_cast<double>(n) * opt.dt;  // t_n = n dt (SPEC.md §0)

    r.arrival_times = VectorXd::Constant(A, std::numeric_limits<double>::quiet_NaN());
    for (const auto& e : detector.events()) r.arrival_times[e.signal] = e.coordinate;
    r.peak_V = r.peak_per_node.maxCoeff();
    r.final_state = std::move(s);
    return r;
}

}  // namespace myoscale::excitation
