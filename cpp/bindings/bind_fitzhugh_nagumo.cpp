// Bindings for excitation/fitzhugh_nagumo (SPEC.md §1.3). Parameters cross as
// the bound FhnParameters (from its table), run settings as the bound option
// structs CableOptions / ImplicitSettings / OdeSettings; the Python layer
// (myoscale.excitation.fitzhugh_nagumo) checks types and shapes and wraps the
// results. The long calls release the GIL (the interrupt hook reacquires it).
#include "common.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::excitation;

VectorXd to_vector(const ArrayD& a, const char* name) {
    const Index n = require_1d(a, name);
    return Eigen::Map<const VectorXd>(a.data(), n);
}

/// Length of an array that is updated in place: it must be exactly float64,
/// 1D, C-contiguous and writeable (a converted copy would lose the update).
Index inplace_length(const py::object& o, const char* name) {
    if (!py::isinstance<py::array>(o))
        throw InputError(std::string(name) + " must be a NumPy array (updated in place)");
    const auto a = py::reinterpret_borrow<py::array>(o);
    if (!a.dtype().is(py::dtype::of<double>()) || a.ndim() != 1 || !(a.flags() & py::array::c_style) ||
        !a.writeable())
        throw InputError(std::string(name) + " must be a writeable C-contiguous 1D float64 array (updated in place)");
    return static_cast<Index>(a.shape(0));
}

double* inplace_data(const py::object& o, const char* name, Index n) {
    if (inplace_length(o, name) != n)
        throw InputError(std::string(name) + " must have length " + std::to_string(n));
    return static_cast<double*>(py::reinterpret_borrow<py::array>(o).mutable_data());
}

py::dict cable_result_dict(const CableResult& r) {
    py::dict d;
    d["n_steps"] = r.n_steps;
    d["stimulus_steps"] = r.stimulus_steps;
    d["snapshot_steps"] = to_numpy(std::vector<std::int64_t>(r.snapshot_steps.begin(), r.snapshot_steps.end()));
    d["snapshots_v"] = to_numpy(r.snapshots_v);
    d["snapshots_w"] = to_numpy(r.snapshots_w);
    d["probe_v"] = to_numpy(r.probe_v);
    d["probe_w"] = to_numpy(r.probe_w);
    d["iterations"] = to_numpy(r.iterations);
    d["steps_done"] = r.steps_done;
    d["diverged_at_step"] = r.diverged_at_step;
    d["interrupted"] = r.interrupted;
    d["v_final"] = to_numpy(r.v_final);
    d["w_final"] = to_numpy(r.w_final);
    return d;
}

void bind_options(py::module_& m) {
    OptionsBinder<ImplicitSettings>(m, "ImplicitSettings", "Settings of the PC corrector / BTCS Newton iteration (SPEC §1.3).")
        .field("tol", &ImplicitSettings::tol, "||dV||_inf (and ||dW||_inf) below which the iteration stops")
        .field("max_iterations", &ImplicitSettings::max_iterations, "SolverError when exceeded");
    OptionsBinder<OdeSettings>(m, "OdeSettings", "Dormand-Prince 5(4) settings of the reaction-only FHN (SPEC §1.3).")
        .field("rtol", &OdeSettings::rtol, "relative tolerance")
        .field("atol", &OdeSettings::atol, "absolute tolerance")
        .field("max_step", &OdeSettings::max_step, "largest step (SPEC §1.3: <= 0.01)")
        .field("first_step", &OdeSettings::first_step, "first trial step")
        .field("max_steps", &OdeSettings::max_steps, "SolverError beyond this many steps");
    OptionsBinder<CableOptions>(m, "CableOptions", "Settings of an FHN cable run (SPEC §1.3).")
        .choice("scheme", &CableOptions::scheme,
                {{"ftcs", CableScheme::Ftcs}, {"pc", CableScheme::PredictorCorrector}, {"btcs", CableScheme::BtcsNewton}},
                "time-stepping scheme")
        .field("dx", &CableOptions::dx, "node spacing (length)")
        .field("dt", &CableOptions::dt, "time step (time)")
        .field("t_end", &CableOptions::t_end, "end time: N = round(t_end/dt) steps")
        .field("frozen_w", &CableOptions::frozen_w, "W == w_frozen, no W equation (eq 4.33)")
        .field("w_frozen", &CableOptions::w_frozen, "the frozen W")
        .field("stimulus_current", &CableOptions::stimulus_current, "Is at node 0 (negative excites)")
        .field("stimulus_duration", &CableOptions::stimulus_duration, "on for the steps n < round(Ts/dt)")
        .choice("stimulus_mode", &CableOptions::stimulus_mode,
                {{"end_node", StimulusMode::EndNode}, {"node_source", StimulusMode::NodeSource}},
                "how Is enters node 0")
        .nested("implicit", &CableOptions::implicit, "PC / BTCS iteration settings (ImplicitSettings)")
        .field("allow_unstable", &CableOptions::allow_unstable, "FTCS above its bound: run, stop at divergence")
        .field("bound_v_lo", &CableOptions::bound_v_lo, "V range of max|f'| in the FTCS bound: lower end")
        .field("bound_v_hi", &CableOptions::bound_v_hi, "V range of max|f'| in the FTCS bound: upper end")
        .field("snapshot_times", &CableOptions::snapshot_times, "record V, W over the cable at these times")
        .field("probe_nodes", &CableOptions::probe_nodes, "record V, W at these nodes after every step");
}

}  // namespace

void bind_fitzhugh_nagumo(py::module_& m) {
    bind_parameters(m, "FhnParameters", fhn_parameter_table());
    bind_options(m);
    m.def(
        "fhn_rest_state",
        [](const FhnParameters& p) {
            const auto r = rest_state(p);
            return py::make_tuple(r.v, r.w);
        },
        py::arg("params"), "(V_R, W_R): f = g = 0 (SPEC §1.3).");
    m.def(
        "fhn_frozen_roots",
        [](const FhnParameters& p, double w) {
            const auto r = frozen_roots(p, w);
            return py::make_tuple(r[0], r[1], r[2]);
        },
        py::arg("params"), py::arg("w_frozen"), "Roots V1 < V2 < V3 of f(V, w_frozen) = 0 (eq 4.33).");
    m.def("fhn_front_speed_frozen", &front_speed_frozen, py::arg("params"), py::arg("w_frozen"),
          "sqrt(c1 c3/6)|V1 + V3 - 2 V2| (eq 4.34).");
    m.def("fhn_heat_equation_dt", &heat_equation_dt, py::arg("c1"), py::arg("dx"), "dx^2/(2 c1).");
    m.def("fhn_max_abs_reaction_derivative", &max_abs_reaction_derivative, py::arg("params"), py::arg("v_lo"),
          py::arg("v_hi"), "max |c2 - c3 V^2| over [v_lo, v_hi].");
    m.def("fhn_ftcs_stability_bound", &ftcs_stability_bound, py::arg("c1"), py::arg("dx"),
          py::arg("max_abs_fprime"), "2/(4 c1/dx^2 + max|f'|) (eq 4.44).");
    m.def(
        "fhn_btcs_min_eigenvalue",
        [](double c1, double dx, double dt, ArrayD fprime) {
            const Index n = require_1d(fprime, "fprime");
            py::gil_scoped_release nogil;
            return btcs_min_eigenvalue(c1, dx, dt, fprime.data(), n);
        },
        py::arg("c1"), py::arg("dx"), py::arg("dt"), py::arg("fprime"),
        "Minimum eigenvalue of I - dt c1 Lap_N - dt diag(fprime) (FHN-EIG).");

    m.def(
        "fhn_cable_memory_bytes", [](const CableOptions& o, Index n) { return cable_memory_bytes(o, n); },
        py::arg("options"), py::arg("n_nodes"), "Bytes a cable run of n_nodes allocates.");
    m.def(
        "fhn_solve_cable",
        [](const FhnParameters& p, const CableOptions& o, ArrayD v0, ArrayD w0, py::object progress) {
            const VectorXd v = to_vector(v0, "v0");
            const VectorXd w = o.frozen_w ? VectorXd() : to_vector(w0, "w0");
            const ProgressFn fn = progress_from(progress);
            CableResult r;
            {
                py::gil_scoped_release nogil;
                r = solve_cable(p, o, v, w, fn);
            }
            return cable_result_dict(r);
        },
        py::arg("params"), py::arg("options"), py::arg("v0"), py::arg("w0"), py::arg("progress") = py::none(),
        "FHN cable run (SPEC §1.3); see excitation/fitzhugh_nagumo.hpp.");

    m.def(
        "fhn_ftcs_advance",
        [](const FhnParameters& p, double dt, double dx, py::object v, py::object w, Index n_steps,
           py::object w_frozen, py::object scratch_v, py::object scratch_w) {
            // In-place FTCS steps on preallocated arrays (the benchmark kernel:
            // no copies, one fused pass per step; optional caller-owned scratch).
            const Index n = inplace_length(v, "v");
            const bool frozen = !w_frozen.is_none();
            const double wf = frozen ? detail::cast_field<double>(w_frozen, "w_frozen", "a number") : 0.0;
            double* vp = inplace_data(v, "v", n);
            double* wp = frozen ? nullptr : inplace_data(w, "w", n);
            double* svp = scratch_v.is_none() ? nullptr : inplace_data(scratch_v, "scratch_v", n);
            double* swp = frozen || scratch_w.is_none() ? nullptr : inplace_data(scratch_w, "scratch_w", n);
            FtcsAdvance r;
            {
                py::gil_scoped_release nogil;
                std::vector<double> vs(svp ? 0 : std::max<Index>(n, 0)), ws(frozen || swp ? 0 : std::max<Index>(n, 0));
                r = fhn_ftcs_advance(p, dt, dx, vp, wp, n, n_steps, frozen ? &wf : nullptr, svp ? svp : vs.data(),
                                     frozen ? nullptr : (swp ? swp : ws.data()));
            }
            if (r.bad_node >= 0)
                throw NumericalError("FTCS: V turned non-finite at step " + std::to_string(r.steps_done + 1) +
                                     ", node " + std::to_string(r.bad_node) + "; v, w hold the state of step " +
                                     std::to_string(r.steps_done));
            if (r.interrupted)
                throw Interrupted("FTCS kernel interrupted after " + std::to_string(r.steps_done) +
                                  " steps; v, w hold that state");
            return r.steps_done;
        },
        py::arg("params"), py::arg("dt"), py::arg("dx"), py::arg("v"), py::arg("w"), py::arg("n_steps"),
        py::arg("w_frozen") = py::none(), py::arg("scratch_v") = py::none(), py::arg("scratch_w") = py::none(),
        "n_steps fused FTCS steps in place (benchmark kernel; optional preallocated scratch); returns the steps done.");

    m.def(
        "fhn_reaction_only",
        [](const FhnParameters& p, double v0, double w0, double t_end, const OdeSettings& s) {
            ReactionTrajectory tr;
            {
                py::gil_scoped_release nogil;
                tr = fhn_reaction_only(p, v0, w0, t_end, s);
            }
            py::dict d;
            d["t"] = to_numpy(tr.t);
            d["v"] = to_numpy(tr.v);
            d["w"] = to_numpy(tr.w);
            d["min_v"] = tr.min_v;
            d["rejected"] = tr.rejected;
            d["interrupted"] = tr.interrupted;
            return d;
        },
        py::arg("params"), py::arg("v0"), py::arg("w0"), py::arg("t_end"), py::arg("settings"),
        "Reaction-only FHN by Dormand-Prince 5(4) (SPEC §1.3, FHN-PP).");
    m.def(
        "fhn_firing_threshold",
        [](const FhnParameters& p, double w0, double v_fires, double v_silent, double t_end, double tol,
           double fire_level, const OdeSettings& s) {
            py::gil_scoped_release nogil;
            return fhn_firing_threshold(p, w0, v_fires, v_silent, t_end, tol, fire_level, s);
        },
        py::arg("params"), py::arg("w0"), py::arg("v_fires"), py::arg("v_silent"), py::arg("t_end"), py::arg("tol"),
        py::arg("fire_level"), py::arg("settings"), "Bisection for the smallest non-firing initial V (FHN-PP).");
}

}  // namespace myoscale::bindings
