// Bindings for excitation/hodgkin_huxley (SPEC.md §1.2). Parameters come in as
// any Python object with the attributes of HodgkinHuxleyParameters (the
// Python dataclass), arrays as float64 NumPy arrays; results go out as NumPy
// arrays in a dict that python/myoscale/excitation/hodgkin_huxley.py wraps.
#include "common.hpp"
#include "myoscale/excitation/hodgkin_huxley.hpp"

namespace myoscale::bindings {

namespace {

using hh::HodgkinHuxleyParameters;

HodgkinHuxleyParameters params_from(const py::object& o) {
    HodgkinHuxleyParameters p;
    p.C = o.attr("C").cast<double>();
    p.E_Na = o.attr("E_Na").cast<double>();
    p.E_K = o.attr("E_K").cast<double>();
    p.E_L = o.attr("E_L").cast<double>();
    p.g_Na = o.attr("g_Na").cast<double>();
    p.g_K = o.attr("g_K").cast<double>();
    p.g_L = o.attr("g_L").cast<double>();
    p.a = o.attr("a").cast<double>();
    p.R = o.attr("R").cast<double>();
    p.cable_unit_factor = o.attr("cable_unit_factor").cast<double>();
    hh::validate(p);
    return p;
}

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

std::vector<double> list_in(const ArrayD& a, const char* name) {
    const Index n = require_1d(a, name);
    return std::vector<double>(a.data(), a.data() + n);
}

template <class T>
py::array_t<std::int64_t> indices_out(const std::vector<T>& v) {
    py::array_t<std::int64_t> out(static_cast<py::ssize_t>(v.size()));
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
}

}  // namespace

void bind_hodgkin_huxley(py::module_& m) {
    m.def(
        "hh_validate_parameters", [](const py::object& p) { params_from(p); }, py::arg("params"),
        "Check HH parameters (C, a, R, u > 0; g >= 0; all finite); raises InputError.");
    m.def(
        "hh_kappa", [](const py::object& p) { return hh::cable_kappa(params_from(p)); }, py::arg("params"),
        "kappa = u a/(2R) in mS (SPEC.md §1.2).");
    m.def("hh_zero_rest_E_L", []() { return hh::kZeroRestE_L; }, "E_L giving zero resting current, mV.");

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
                    const hh::GateRates r = hh::gate_rates(v[i]);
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
                    const hh::Gates g = hh::gate_equilibrium(v[i]);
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
        [](const py::object& params, ArrayD V, ArrayD n, ArrayD mm, ArrayD h) {
            const auto p = params_from(params);
            const Index size = flat_size(V);
            if (flat_size(n) != size || flat_size(mm) != size || flat_size(h) != size)
                throw InputError("V, n, m, h must have the same size");
            py::array_t<double> out(static_cast<py::ssize_t>(size));
            double* o = out.mutable_data();
            const double *v = V.data(), *pn = n.data(), *pm = mm.data(), *ph = h.data();
            for (Index i = 0; i < size; ++i) o[i] = hh::ionic_current(p, v[i], {pn[i], pm[i], ph[i]});
            return out;
        },
        py::arg("params"), py::arg("V"), py::arg("n"), py::arg("m"), py::arg("h"),
        "I_ion in uA/cm^2 at the flattened arrays (SPEC.md §1.2).");

    m.def(
        "hh_thomas_solve",
        [](ArrayD sub, ArrayD diag, ArrayD sup, ArrayD rhs) {
            const Index n = require_1d(diag, "diag");
            const VectorXd a = vector_in(sub, n, "sub"), c = vector_in(sup, n, "sup"), d = vector_in(rhs, n, "rhs");
            VectorXd x(n), work(n);
            hh::thomas_solve(n, a.data(), diag.data(), c.data(), d.data(), x.data(), work.data());
            return to_numpy(x);
        },
        py::arg("sub"), py::arg("diag"), py::arg("sup"), py::arg("rhs"),
        "Tridiagonal solve (Thomas, no pivoting); sub[0] and sup[-1] are unused.");

    m.def(
        "hh_cable_step",
        [](const py::object& params, ArrayD V, ArrayD n, ArrayD mm, ArrayD h, double dx, double dt,
           double stimulus_current, double tol, int max_iterations, long step_index) {
            const auto p = params_from(params);
            const Index size = require_1d(V, "V");
            hh::CableState s{vector_in(V, size, "V"), vector_in(n, size, "n"), vector_in(mm, size, "m"),
                             vector_in(h, size, "h")};
            hh::StepWorkspace w;
            hh::IterationControl ctl{tol, max_iterations};
            int it = 0;
            {
                py::gil_scoped_release nogil;
                it = hh::cable_step(s, p, dx, dt, stimulus_current, ctl, w, step_index);
            }
            return py::make_tuple(to_numpy(s.V), to_numpy(s.n), to_numpy(s.m), to_numpy(s.h), it);
        },
        py::arg("params"), py::arg("V"), py::arg("n"), py::arg("m"), py::arg("h"), py::arg("dx"), py::arg("dt"),
        py::arg("stimulus_current"), py::arg("tol"), py::arg("max_iterations"), py::arg("step_index"),
        "One backward-Euler step with the fixed-point iteration; returns (V, n, m, h, iterations).");

    m.def(
        "hh_solve_cable",
        [](const py::object& params, double length, double dx, double dt, double t_end, double stimulus_current,
           double stimulus_duration, double tol, int max_iterations, ArrayD probe_x, ArrayD snapshot_times,
           ArrayD arrival_x, double arrival_level, py::object progress) {
            const auto p = params_from(params);
            hh::CableRunOptions o;
            o.length = length;
            o.dx = dx;
            o.dt = dt;
            o.t_end = t_end;
            o.stimulus_current = stimulus_current;
            o.stimulus_duration = stimulus_duration;
            o.iteration = {tol, max_iterations};
            o.probe_x = list_in(probe_x, "probe_x");
            o.snapshot_times = list_in(snapshot_times, "snapshot_times");
            o.arrival_x = list_in(arrival_x, "arrival_x");
            o.arrival_level = arrival_level;
            if (!progress.is_none())
                o.progress = [progress](long done, long total) {
                    py::gil_scoped_acquire gil;
                    const py::object keep = progress(done, total);
                    return keep.is_none() || keep.cast<bool>();
                };
            hh::CableRunResult r;
            {
                py::gil_scoped_release nogil;
                r = hh::solve_cable(p, o);
            }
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
            d["final_V"] = to_numpy(r.final_state.V);
            d["final_n"] = to_numpy(r.final_state.n);
            d["final_m"] = to_numpy(r.final_state.m);
            d["final_h"] = to_numpy(r.final_state.h);
            return d;
        },
        py::arg("params"), py::arg("length"), py::arg("dx"), py::arg("dt"), py::arg("t_end"),
        py::arg("stimulus_current"), py::arg("stimulus_duration"), py::arg("tol"), py::arg("max_iterations"),
        py::arg("probe_x"), py::arg("snapshot_times"), py::arg("arrival_x"), py::arg("arrival_level"),
        py::arg("progress") = py::none(),
        "Run the HH cable from rest (SPEC.md §1.2); see excitation/hodgkin_huxley.hpp.");
}

}  // namespace myoscale::bindings
