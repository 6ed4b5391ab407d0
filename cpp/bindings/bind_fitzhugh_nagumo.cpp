// Bindings for excitation/fitzhugh_nagumo (SPEC.md §1.3). Parameters cross as
// a 7-tuple (c1, c2, c3, c4, c5, a, b); the Python layer
// (myoscale.excitation.fitzhugh_nagumo) validates and wraps the results.
#include "common.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/excitation/fitzhugh_nagumo.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::fhn;
using ParamTuple = std::tuple<double, double, double, double, double, double, double>;

FhnParameters to_params(const ParamTuple& t) {
    FhnParameters p;
    std::tie(p.c1, p.c2, p.c3, p.c4, p.c5, p.a, p.b) = t;
    validate(p);
    return p;
}

ParamTuple from_params(const FhnParameters& p) { return {p.c1, p.c2, p.c3, p.c4, p.c5, p.a, p.b}; }

CableScheme to_scheme(const std::string& s) {
    if (s == "ftcs") return CableScheme::Ftcs;
    if (s == "pc") return CableScheme::PredictorCorrector;
    if (s == "btcs") return CableScheme::BtcsNewton;
    throw InputError("scheme must be 'ftcs', 'pc' or 'btcs', got '" + s + "'");
}

StimulusMode to_stim_mode(const std::string& s) {
    if (s == "end_node") return StimulusMode::EndNode;
    if (s == "node_source") return StimulusMode::NodeSource;
    throw InputError("stim_mode must be 'end_node' or 'node_source', got '" + s + "'");
}

std::vector<Index> to_index_vector(const ArrayI& a, const char* name) {
    if (a.ndim() != 1) throw InputError(std::string(name) + " must be a 1D integer array");
    return std::vector<Index>(a.data(), a.data() + a.shape(0));
}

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

OdeSettings ode_settings(double rtol, double atol, double max_step) {
    OdeSettings s;
    s.rtol = rtol;
    s.atol = atol;
    s.max_step = max_step;
    s.first_step = std::min(1e-3, max_step);
    return s;
}

}  // namespace

void bind_fitzhugh_nagumo(py::module_& m) {
    bind_parameters(m, "FhnParameters", parameter_table());
    m.def("fhn_parameter_set", [](const std::string& name) { return from_params(parameter_set(name)); },
          py::arg("name"), "(c1, c2, c3, c4, c5, a, b) of the named set S1, S2 or S3 (SPEC §1.3).");
    m.def(
        "fhn_rest_state",
        [](const ParamTuple& p) {
            const auto r = rest_state(to_params(p));
            return py::make_tuple(r.v, r.w);
        },
        py::arg("params"), "(V_R, W_R): f = g = 0 (SPEC §1.3).");
    m.def(
        "fhn_frozen_roots",
        [](const ParamTuple& p, double w) {
            const auto r = frozen_roots(to_params(p), w);
            return py::make_tuple(r[0], r[1], r[2]);
        },
        py::arg("params"), py::arg("w_frozen"), "Roots V1 < V2 < V3 of f(V, w_frozen) = 0 (eq 4.33).");
    m.def(
        "fhn_front_speed_frozen", [](const ParamTuple& p, double w) { return front_speed_frozen(to_params(p), w); },
        py::arg("params"), py::arg("w_frozen"), "sqrt(c1 c3/6)|V1 + V3 - 2 V2| (eq 4.34).");
    m.def("fhn_heat_equation_dt", &heat_equation_dt, py::arg("c1"), py::arg("dx"), "dx^2/(2 c1).");
    m.def(
        "fhn_max_abs_reaction_derivative",
        [](const ParamTuple& p, double lo, double hi) { return max_abs_reaction_derivative(to_params(p), lo, hi); },
        py::arg("params"), py::arg("v_lo"), py::arg("v_hi"), "max |c2 - c3 V^2| over [v_lo, v_hi].");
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
        "fhn_solve_tridiagonal",
        [](ArrayD sub, ArrayD diag, ArrayD sup, ArrayD rhs) {
            const Index n = require_1d(diag, "diag");
            for (auto* a : {&sub, &sup, &rhs})
                if (require_1d(*a, "sub/sup/rhs") != n)
                    throw InputError("sub, sup and rhs must have the length of diag (" + std::to_string(n) + ")");
            VectorXd x = Eigen::Map<const VectorXd>(rhs.data(), n);
            {
                py::gil_scoped_release nogil;
                solve_tridiagonal(sub.data(), diag.data(), sup.data(), x.data(), n);
            }
            return to_numpy(x);
        },
        py::arg("sub"), py::arg("diag"), py::arg("sup"), py::arg("rhs"),
        "Thomas algorithm (sub[0], sup[-1] ignored); SolverError on a zero pivot.");

    m.def(
        "fhn_solve_cable",
        [](const ParamTuple& params, const std::string& scheme, double dx, double dt, Index n_steps, bool frozen_w,
           double w_frozen, double stim_current, Index stim_steps, const std::string& stim_mode, double tol,
           int max_iterations, bool allow_unstable, double bound_v_lo, double bound_v_hi, ArrayI snapshot_steps,
           ArrayI probe_nodes, ArrayD v0, ArrayD w0) {
            const FhnParameters p = to_params(params);
            CableOptions o;
            o.scheme = to_scheme(scheme);
            o.dx = dx;
            o.dt = dt;
            o.n_steps = n_steps;
            o.frozen_w = frozen_w;
            o.w_frozen = w_frozen;
            o.stim_current = stim_current;
            o.stim_steps = stim_steps;
            o.stim_mode = to_stim_mode(stim_mode);
            o.implicit.tol = tol;
            o.implicit.max_iterations = max_iterations;
            o.allow_unstable = allow_unstable;
            o.bound_v_lo = bound_v_lo;
            o.bound_v_hi = bound_v_hi;
            o.snapshot_steps = to_index_vector(snapshot_steps, "snapshot_steps");
            o.probe_nodes = to_index_vector(probe_nodes, "probe_nodes");
            const VectorXd v = to_vector(v0, "v0");
            const VectorXd w = frozen_w ? VectorXd() : to_vector(w0, "w0");
            CableResult r;
            {
                py::gil_scoped_release nogil;
                r = solve_cable(p, o, v, w);
            }
            py::dict d;
            d["snapshot_steps"] = to_numpy(std::vector<std::int64_t>(r.snapshot_steps.begin(), r.snapshot_steps.end()));
            d["snapshots_v"] = to_numpy(r.snapshots_v);
            d["snapshots_w"] = to_numpy(r.snapshots_w);
            d["probe_v"] = to_numpy(r.probe_v);
            d["probe_w"] = to_numpy(r.probe_w);
            d["iterations"] = to_numpy(r.iterations);
            d["steps_done"] = r.steps_done;
            d["diverged_at_step"] = r.diverged_at_step;
            d["v_final"] = to_numpy(r.v_final);
            d["w_final"] = to_numpy(r.w_final);
            return d;
        },
        py::arg("params"), py::arg("scheme"), py::arg("dx"), py::arg("dt"), py::arg("n_steps"), py::arg("frozen_w"),
        py::arg("w_frozen"), py::arg("stim_current"), py::arg("stim_steps"), py::arg("stim_mode"), py::arg("tol"),
        py::arg("max_iterations"), py::arg("allow_unstable"), py::arg("bound_v_lo"), py::arg("bound_v_hi"),
        py::arg("snapshot_steps"), py::arg("probe_nodes"), py::arg("v0"), py::arg("w0"),
        "FHN cable run (SPEC §1.3); see excitation/fitzhugh_nagumo.hpp.");

    m.def(
        "fhn_ftcs_advance",
        [](const ParamTuple& params, double dt, double dx, py::object v, py::object w, Index n_steps,
           py::object w_frozen, py::object scratch_v, py::object scratch_w) {
            // In-place FTCS steps on preallocated arrays (benchmark kernel: no copies,
            // one fused pass per step). v (and w) are ping-ponged with scratch buffers.
            const FhnParameters p = to_params(params);
            require_at_least("n_steps", n_steps, 0);
            require_positive("dt", dt);
            require_positive("dx", dx);
            const Index n = inplace_length(v, "v");
            require_at_least("len(v)", n, 2);
            const bool frozen = !w_frozen.is_none();
            const double wf = frozen ? w_frozen.cast<double>() : 0.0;
            double* vp = inplace_data(v, "v", n);
            double* wp = frozen ? nullptr : inplace_data(w, "w", n);
            // Optional caller-owned scratch (the benchmark preallocates it, as the NumPy code does).
            double* svp = scratch_v.is_none() ? nullptr : inplace_data(scratch_v, "scratch_v", n);
            double* swp = frozen || scratch_w.is_none() ? nullptr : inplace_data(scratch_w, "scratch_w", n);
            Index bad = -1, at = 0;
            {
                py::gil_scoped_release nogil;
                std::vector<double> vs(svp ? 0 : n), ws(frozen || swp ? 0 : n);
                double *a = vp, *b = svp ? svp : vs.data(), *aw = wp;
                double* bw = frozen ? nullptr : (swp ? swp : ws.data());
                for (Index s = 0; s < n_steps && bad < 0; ++s) {
                    bad = fhn_ftcs_step(p, dt, dx, a, aw, b, bw, n, frozen ? &wf : nullptr, -1, 0.0);
                    at = s + 1;
                    std::swap(a, b);
                    std::swap(aw, bw);
                }
                if (a != vp) {
                    std::copy(a, a + n, vp);
                    if (!frozen) std::copy(aw, aw + n, wp);
                }
            }
            if (bad >= 0)
                throw NumericalError("FTCS: V turned non-finite at step " + std::to_string(at) + ", node " +
                                     std::to_string(bad));
        },
        py::arg("params"), py::arg("dt"), py::arg("dx"), py::arg("v"), py::arg("w"), py::arg("n_steps"),
        py::arg("w_frozen") = py::none(), py::arg("scratch_v") = py::none(), py::arg("scratch_w") = py::none(),
        "n_steps fused FTCS steps in place (benchmark kernel; optional preallocated scratch).");

    m.def(
        "fhn_front_position",
        [](ArrayD v, double dx, double level) {
            const Index n = require_1d(v, "v");
            return front_position(v.data(), n, dx, level);
        },
        py::arg("v"), py::arg("dx"), py::arg("level") = 0.0, "Rightmost upward interpolated crossing (NaN if none).");

    m.def(
        "fhn_reaction_only",
        [](const ParamTuple& params, double v0, double w0, double t_end, double rtol, double atol, double max_step) {
            const FhnParameters p = to_params(params);
            ReactionTrajectory tr;
            {
                py::gil_scoped_release nogil;
                tr = fhn_reaction_only(p, v0, w0, t_end, ode_settings(rtol, atol, max_step));
            }
            py::dict d;
            d["t"] = to_numpy(tr.t);
            d["v"] = to_numpy(tr.v);
            d["w"] = to_numpy(tr.w);
            d["min_v"] = tr.min_v;
            d["rejected"] = tr.rejected;
            return d;
        },
        py::arg("params"), py::arg("v0"), py::arg("w0"), py::arg("t_end"), py::arg("rtol"), py::arg("atol"),
        py::arg("max_step"), "Reaction-only FHN by Dormand-Prince 5(4) (SPEC §1.3, FHN-PP).");
    m.def(
        "fhn_firing_threshold",
        [](const ParamTuple& params, double w0, double v_fires, double v_silent, double t_end, double tol,
           double fire_level, double rtol, double atol, double max_step) {
            const FhnParameters p = to_params(params);
            py::gil_scoped_release nogil;
            return fhn_firing_threshold(p, w0, v_fires, v_silent, t_end, tol, fire_level,
                                        ode_settings(rtol, atol, max_step));
        },
        py::arg("params"), py::arg("w0"), py::arg("v_fires"), py::arg("v_silent"), py::arg("t_end"), py::arg("tol"),
        py::arg("fire_level"), py::arg("rtol"), py::arg("atol"), py::arg("max_step"),
        "Bisection for the smallest non-firing initial V (FHN-PP).");
}

}  // namespace myoscale::bindings
