// Bindings for excitation/hodgkin_huxley (SPEC.md §1.2). Parameters cross as
// the bound HhParameters (from its table), run settings as the bound
// HhCableOptions / HhIterationControl; arrays as float64 NumPy arrays; results
// go out as NumPy arrays in a dict that python/myoscale/excitation/hodgkin_huxley.py
// wraps. The long calls release the GIL (the interrupt hook reacquires it).
#include <array>

#include "common.hpp"
#include "myoscale/excitation/hodgkin_huxley.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::excitation;

/// Flat length of an array of any shape (the Python layer restores the shape).
Index flat_size(const ArrayD& a) { return static_cast<Index>(a.size()); }

py::array_t<double> rows_out(Index rows, Index cols) {
    return py::array_t<double>({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(cols)});
}

VectorXd vector_in(const ArrayD& a, Index n, const char* name) {
    if (require_1d(a, name) != n)
        throw InputError(std::string(name) + " must have length " + std::to_string(n) + ", got " +
                         std::to_string(a.shape(0)));
    return Eigen::Map<const VectorXd>(a.data(), n);
}

template <class T>
py::array_t<std::int64_t> indices_out(const std::vector<T>& v) {
    py::array_t<std::int64_t> out(static_cast<py::ssize_t>(v.size()));
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

py::dict cable_result_dict(const HhCableResult& r) {
    py::dict d;
    d["x"] = to_numpy(r.x);
    d["t"] = to_numpy(r.t);
    d["probe_nodes"] = indices_out(r.probe_nodes);
    d["probe_V"] = to_numpy(r.probe_V);
    d["snapshot_steps"] = indices_out(r.snapshot_steps);
    d["snapshots"] = to_numpy(r.snapshots);
    d["arrival_nodes"] = indices_out(r.arrival_nodes);
    d["arrival_times"] = to_numpy(r.arrival_times);
    d["peak_per_node"] = to_numpy(r.peak_per_node);
    d["peak_V"] = r.peak_V;
    d["iterations"] = indices_out(r.iterations);
    d["steps_requested"] = r.steps_requested;
    d["steps_done"] = r.steps_done;
    d["interrupted"] = r.interrupted;
    d["final_V"] = to_numpy(r.final_state.V);
    d["final_n"] = to_numpy(r.final_state.n);
    d["final_m"] = to_numpy(r.final_state.m);
    d["final_h"] = to_numpy(r.final_state.h);
    return d;
}

}  // namespace

void bind_hodgkin_huxley(py::module_& m) {
    auto params = bind_parameters(m, "HhParameters", hh_parameter_table());
    params.def_property_readonly("kappa", &cable_kappa, "Axial coupling kappa = u a/(2R) in mS (SPEC.md §1.2).");
    OptionsBinder<IterationControl>(m, "HhIterationControl", "The HH fixed-point (Mascagni) iteration (SPEC.md §1.2).")
        .field("tol", &IterationControl::tol, "on ||V^{nu+1} - V^nu||_inf, mV")
        .field("max_iterations", &IterationControl::max_iterations, "linear solves per step before SolverError");
    OptionsBinder<HhCableOptions>(m, "HhCableOptions", "Settings of an HH cable run from rest (SPEC.md §1.2).")
        .field("length", &HhCableOptions::length, "cable length L, cm (a multiple of dx)")
        .field("dx", &HhCableOptions::dx, "node spacing, cm")
        .field("dt", &HhCableOptions::dt, "time step, ms")
        .field("t_end", &HhCableOptions::t_end, "end time, ms: N = round(t_end/dt) steps")
        .field("stimulus_current", &HhCableOptions::stimulus_current, "Is, uA")
        .field("stimulus_duration", &HhCableOptions::stimulus_duration, "Ts, ms: on for the steps n < round(Ts/dt)")
        .choice("scheme", &HhCableOptions::scheme,
                {{"backward_euler", HhScheme::BackwardEuler}, {"crank_nicolson", HhScheme::CrankNicolson}},
                "time scheme: SPEC.md §1.2 backward Euler (first order) or Hines' staggered Crank-Nicolson "
                "(second order, extension)")
        .nested("iteration", &HhCableOptions::iteration,
                "fixed-point iteration settings (HhIterationControl; backward Euler only)")
        .field("probe_x", &HhCableOptions::probe_x, "history of V at the nearest nodes, cm")
        .field("snapshot_times", &HhCableOptions::snapshot_times, "V over the cable at the nearest time levels, ms")
        .field("arrival_x", &HhCableOptions::arrival_x, "first V >= arrival_level at the nearest nodes, cm")
        .field("arrival_level", &HhCableOptions::arrival_level, "mV");

    m.def("hh_zero_rest_E_L", []() { return kZeroRestE_L; }, "E_L giving zero resting current, mV.");

    m.def(
        "hh_rates",
        [](ArrayD V) {
            const Index n = flat_size(V);
            auto out = rows_out(6, n);
            double* o = out.mutable_data();
            const double* v = V.data();
            {
                py::gil_scoped_release nogil;
                for (Index i = 0; i < n; ++i) {
                    const GateRates r = gate_rates(v[i]);
                    o[i] = r.alpha_n;
                    o[n + i] = r.beta_n;
                    o[2 * n + i] = r.alpha_m;
                    o[3 * n + i] = r.beta_m;
                    o[4 * n + i] = r.alpha_h;
                    o[5 * n + i] = r.beta_h;
                }
            }
            return out;
        },
        py::arg("V"),
        "Rows alpha_n, beta_n, alpha_m, beta_m, alpha_h, beta_h (1/ms) at the flattened V (mV).");

    m.def(
        "hh_gate_equilibrium",
        [](ArrayD V) {
            const Index n = flat_size(V);
            auto out = rows_out(3, n);
            double* o = out.mutable_data();
            const double* v = V.data();
            {
                py::gil_scoped_release nogil;
                for (Index i = 0; i < n; ++i) {
                    const Gates g = gate_equilibrium(v[i]);
                    o[i] = g.n;
                    o[n + i] = g.m;
                    o[2 * n + i] = g.h;
                }
            }
            return out;
        },
        py::arg("V"), "Rows n, m, h of the gate equilibria at the flattened V (eq 4.30).");

    m.def(
        "hh_ionic_current",
        [](const HhParameters& p, ArrayD V, ArrayD n, ArrayD mm, ArrayD h) {
            validate(p);
            const Index size = flat_size(V);
            if (flat_size(n) != size || flat_size(mm) != size || flat_size(h) != size)
                throw InputError("V, n, m, h must have the same size");
            py::array_t<double> out(static_cast<py::ssize_t>(size));
            double* o = out.mutable_data();
            const double *v = V.data(), *pn = n.data(), *pm = mm.data(), *ph = h.data();
            for (Index i = 0; i < size; ++i) o[i] = ionic_current(p, v[i], {pn[i], pm[i], ph[i]});
            return out;
        },
        py::arg("params"), py::arg("V"), py::arg("n"), py::arg("m"), py::arg("h"),
        "I_ion in uA/cm^2 at the flattened arrays (SPEC.md §1.2).");

    m.def(
        "hh_cable_step",
        [](const HhParameters& p, const std::array<ArrayD, 4>& state, double dx, double dt, double stimulus_current,
           const IterationControl& ctl, long step_index) {
            validate(p);
            const Index size = require_1d(state[0], "V");
            HhCableState s{vector_in(state[0], size, "V"), vector_in(state[1], size, "n"),
                           vector_in(state[2], size, "m"), vector_in(state[3], size, "h")};
            StepWorkspace w;
            int it = 0;
            {
                py::gil_scoped_release nogil;
                it = cable_step(s, p, dx, dt, stimulus_current, ctl, w, step_index);
            }
            return py::make_tuple(to_numpy(s.V), to_numpy(s.n), to_numpy(s.m), to_numpy(s.h), it);
        },
        py::arg("params"), py::arg("state"), py::arg("dx"), py::arg("dt"), py::arg("stimulus_current"),
        py::arg("iteration"), py::arg("step_index"),
        "One backward-Euler step from state = (V, n, m, h) with the fixed-point iteration; returns "
        "(V, n, m, h, iterations).");

    m.def(
        "hh_solve_cable",
        [](const HhParameters& p, const HhCableOptions& o, py::object progress) {
            const ProgressFn fn = progress_from(progress);
            HhCableResult r;
            {
                py::gil_scoped_release nogil;
                r = solve_cable(p, o, fn);
            }
            return cable_result_dict(r);
        },
        py::arg("params"), py::arg("options"), py::arg("progress") = py::none(),
        "Run the HH cable from rest (SPEC.md §1.2); see excitation/hodgkin_huxley.hpp.");
}

}  // namespace myoscale::bindings
