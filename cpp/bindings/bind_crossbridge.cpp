// Bindings for crossbridge/huxley (SPEC.md §5): rates, bounds, the FTFS and
// characteristic-line solvers, analytic steady state, moments and V_max.
// The rates cross as the table-bound HuxleyParameters (plus its two choices
// g3_form and coupling), a run as HuxleyGrid, HuxleyDrive and
// HuxleyStepOptions. Python (myoscale.crossbridge) checks types and shapes;
// the core checks ranges.
#include "common.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/crossbridge/huxley.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::crossbridge;

/// Apply a scalar function of x elementwise over a 1D array, GIL released.
template <class Fn>
py::array_t<double> map_1d(const ArrayD& x, const char* name, Fn fn) {
    const Index n = require_1d(x, name);
    py::array_t<double> out(static_cast<py::ssize_t>(n));
    const double* in = x.data();
    double* o = out.mutable_data();
    {
        py::gil_scoped_release nogil;
        for (Index i = 0; i < n; ++i) o[i] = fn(in[i]);
    }
    return out;
}

py::dict run_to_dict(const HuxleyRun& r) {
    py::dict d;
    d["x"] = to_numpy(r.x);
    d["n"] = to_numpy(r.n);
    d["t"] = to_numpy(r.t);
    d["max_abs_n"] = to_numpy(r.max_abs_n);
    d["max_n"] = to_numpy(r.max_n);
    d["q0"] = to_numpy(r.q0);
    d["q1"] = to_numpy(r.q1);
    d["q2"] = to_numpy(r.q2);
    d["force"] = to_numpy(r.force);
    d["stiffness"] = to_numpy(r.stiffness);
    d["snapshots"] = to_numpy(r.snapshots);
    d["snapshot_t"] = to_numpy(r.snapshot_t);
    d["steps_requested"] = r.steps_requested;
    d["steps_done"] = r.steps_done;
    d["diverged"] = r.diverged;
    d["diverged_at_step"] = r.diverged_at_step;
    d["interrupted"] = r.interrupted;
    d["stability_bound"] = r.stability_bound;
    d["above_bound"] = r.above_bound;
    return d;
}

template <class Choice>
Choice parse_choice(const char* what, const std::vector<std::pair<std::string, Choice>>& names, py::handle h) {
    std::string list;
    for (const auto& p : names) list += (list.empty() ? "'" : ", '") + p.first + "'";
    if (py::isinstance<py::str>(h)) {
        const std::string v = py::str(h);
        for (const auto& p : names)
            if (p.first == v) return p.second;
    }
    throw InputError(std::string("huxley.") + what + " must be one of " + list + "; got " + std::string(py::repr(h)));
}

template <class Choice>
std::string choice_name(const std::vector<std::pair<std::string, Choice>>& names, Choice c) {
    for (const auto& p : names)
        if (p.second == c) return p.first;
    return "?";
}

const std::vector<std::pair<std::string, G3Form>> kG3Forms = {{"linear", G3Form::Linear},
                                                              {"proportional", G3Form::Proportional}};
const std::vector<std::pair<std::string, Coupling>> kCouplings = {{"strong", Coupling::Strong},
                                                                  {"loose", Coupling::Loose}};

}  // namespace

void bind_crossbridge(py::module_& m) {
    auto huxley = bind_parameters(m, "HuxleyParameters", huxley_parameter_table());
    huxley.def_property(
            "g3_form", [](const HuxleyParameters& p) { return choice_name(kG3Forms, p.g3_form); },
            [](HuxleyParameters& p, py::handle h) { p.g3_form = parse_choice("g3_form", kG3Forms, h); },
            "[A] form of g for x > r: 'linear' g1 x/r + g3 (x/r - 1), 'proportional' g3 x/r")
        .def_property(
            "coupling", [](const HuxleyParameters& p) { return choice_name(kCouplings, p.coupling); },
            [](HuxleyParameters& p, py::handle h) { p.coupling = parse_choice("coupling", kCouplings, h); },
            "[A] coupling of alpha and p(l): 'strong' or 'loose' (eqs 3.20-3.21)");
    // Equality includes the two choices (the table's __eq__ sees only the numbers).
    huxley.attr("__eq__") = py::cpp_function(
        [](const HuxleyParameters& a, py::object other) {
            if (!py::isinstance<HuxleyParameters>(other)) return false;
            const auto& b = other.cast<const HuxleyParameters&>();
            return a.f1 == b.f1 && a.g1 == b.g1 && a.g2 == b.g2 && a.g3 == b.g3 && a.r == b.r &&
                   a.f_prime == b.f_prime && a.g_prime == b.g_prime && a.huxley_C == b.huxley_C &&
                   a.g3_form == b.g3_form && a.coupling == b.coupling;
        },
        py::name("__eq__"), py::is_method(huxley), "Equal rates and choices.");
    OptionsBinder<GridOptions>(m, "HuxleyGrid", "Nodes x_k = k dx on [x_min, x_max] (both multiples of dx).")
        .field("dx", &GridOptions::dx, "node spacing")
        .field("x_min", &GridOptions::x_min, "lower end")
        .field("x_max", &GridOptions::x_max, "upper end");
    OptionsBinder<Drive>(m, "HuxleyDrive", "Velocity, activation and overlap of a run (crossbridge/huxley.hpp).")
        .field("v", &Drive::v, "v per step (1 entry: constant)")
        .field("alpha", &Drive::alpha, "alpha per time level (1 entry: constant)")
        .field("overlap", &Drive::overlap, "overlap factor p(l)");
    OptionsBinder<StepOptions>(m, "HuxleyStepOptions", "Time steps of a run (crossbridge/huxley.hpp).")
        .field("dt", &StepOptions::dt, "time step")
        .field("steps", &StepOptions::steps, "N = round(T/dt)")
        .field("allow_unstable", &StepOptions::allow_unstable, "run above the stability bound")
        .field("record_every", &StepOptions::record_every, "snapshot every k steps (0: none)");

    m.def(
        "huxley_rates",
        [](const HuxleyParameters& p, ArrayD x) {
            return py::make_tuple(map_1d(x, "x", [&](double xi) { return huxley_f(xi, p); }),
                                  map_1d(x, "x", [&](double xi) { return huxley_g(xi, p); }));
        },
        py::arg("params"), py::arg("x"), "(f(x), g(x)) of eqs 4.3–4.4.");
    m.def(
        "huxley_overlap_factor", [](ArrayD l) { return map_1d(l, "l", overlap_factor); }, py::arg("l"),
        "p(l) of eq 3.22, clipped to [0, 1].");
    m.def("huxley_max_total_rate", &max_total_rate, py::arg("params"), py::arg("alpha"), py::arg("x_min"),
          py::arg("x_max"), "max over [x_min, x_max] of the total rate b (max(f + g) for alpha = 1).");
    m.def("huxley_ftfs_stability_bound", &ftfs_stability_bound, py::arg("dx"), py::arg("v_abs"),
          py::arg("max_rate"), "2/(2|v|/dx + max rate) (SPEC.md §5.2).");
    m.def("huxley_cfl_reference_step", &cfl_reference_step, py::arg("dx"), py::arg("v_abs"), "dx/|v|.");
    m.def("huxley_characteristic_stability_bound", &characteristic_stability_bound, py::arg("max_rate"),
          "2/max rate (SPEC.md §5.2).");
    m.def(
        "huxley_moments",
        [](ArrayD x, ArrayD n) {
            const Index k = require_1d(x, "x");
            if (require_1d(n, "n") != k)
                throw InputError("n must have the same length as x (" + std::to_string(k) + "), got " +
                                 std::to_string(n.shape(0)));
            const Moments mo = trapezoid_moments(x.data(), n.data(), k);
            return py::make_tuple(mo.q0, mo.q1, mo.q2);
        },
        py::arg("x"), py::arg("n"), "(Q0, Q1, Q2) by the trapezoidal rule.");
    m.def(
        "huxley_solve_ftfs",
        [](const HuxleyParameters& p, const GridOptions& grid, const Drive& d, const StepOptions& o, py::object n0,
           py::object progress) {
            const UniformGrid g = make_grid(grid.dx, grid.x_min, grid.x_max);
            VectorXd init = VectorXd::Zero(g.size());
            if (!n0.is_none()) {
                const ArrayD a = n0.cast<ArrayD>();
                const Index k = require_1d(a, "n0");
                init = Eigen::Map<const VectorXd>(a.data(), k);
            }
            const ProgressFn fn = progress_from(progress);
            HuxleyRun r;
            {
                py::gil_scoped_release nogil;
                r = solve_ftfs(p, g, d, o, init, fn);
            }
            if (r.interrupted) clear_interrupt();
            return run_to_dict(r);
        },
        py::arg("params"), py::arg("grid"), py::arg("drive"), py::arg("steps"), py::arg("n0") = py::none(),
        py::arg("progress") = py::none(), "FTFS upwind run (eq 4.5); see crossbridge/huxley.hpp.");
    m.def(
        "huxley_solve_characteristic",
        [](const HuxleyParameters& p, const GridOptions& grid, const Drive& d, const StepOptions& o,
           py::object progress) {
            const UniformGrid g = make_grid(grid.dx, grid.x_min, grid.x_max);
            const ProgressFn fn = progress_from(progress);
            HuxleyRun r;
            {
                py::gil_scoped_release nogil;
                r = solve_characteristic(p, g, d, o, fn);
            }
            if (r.interrupted) clear_interrupt();
            return run_to_dict(r);
        },
        py::arg("params"), py::arg("grid"), py::arg("drive"), py::arg("steps"), py::arg("progress") = py::none(),
        "Characteristic-line run (eqs 4.6–4.9); see crossbridge/huxley.hpp.");
    m.def(
        "huxley_steady_state",
        [](const HuxleyParameters& p, ArrayD x, double v, double alpha, double overlap) {
            return map_1d(x, "x", [&](double xi) { return steady_state(xi, v, p, alpha, overlap); });
        },
        py::arg("params"), py::arg("x"), py::arg("v"), py::arg("alpha"), py::arg("overlap"),
        "Analytic steady state n_s(x) (eq 4.10; v = 0 fixed point; v < 0 lengthening).");
    m.def(
        "huxley_q1_steady",
        [](const HuxleyParameters& p, ArrayD v, double alpha, double overlap) {
            return map_1d(v, "v", [&](double vi) { return q1_steady(vi, p, alpha, overlap); });
        },
        py::arg("params"), py::arg("v"), py::arg("alpha"), py::arg("overlap"), "Q1(v) of eq 4.11.");
    m.def(
        "huxley_q0_steady",
        [](const HuxleyParameters& p, ArrayD v, double alpha, double overlap) {
            return map_1d(v, "v", [&](double vi) { return q0_steady(vi, p, alpha, overlap); });
        },
        py::arg("params"), py::arg("v"), py::arg("alpha"), py::arg("overlap"), "Q0(v) = ∫ n_s dx (analytic).");
    m.def("huxley_max_shortening_velocity", &max_shortening_velocity, py::arg("params"),
          "V_max, the root of Q1(v).");
    m.def(
        "huxley_isometric",
        [](const HuxleyParameters& p, ArrayD x, double t, ArrayD n0, double alpha, double overlap) {
            const Index k = require_1d(x, "x");
            if (require_1d(n0, "n0") != k)
                throw InputError("n0 must have one value per x (" + std::to_string(k) + "), got " +
                                 std::to_string(n0.shape(0)));
            py::array_t<double> out(static_cast<py::ssize_t>(k));
            for (Index i = 0; i < k; ++i)
                out.mutable_data()[i] = isometric_solution(x.data()[i], t, n0.data()[i], p, alpha, overlap);
            return out;
        },
        py::arg("params"), py::arg("x"), py::arg("t"), py::arg("n0"), py::arg("alpha"), py::arg("overlap"),
        "Isometric solution (eq 4.12).");
}

}  // namespace myoscale::bindings
