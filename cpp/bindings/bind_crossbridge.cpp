// Bindings for crossbridge/huxley (SPEC.md §5): rates, bounds, the FTFS and
// characteristic-line solvers, analytic steady state, moments and V_max.
// Python (myoscale.crossbridge) validates first; the core re-checks.
#include "common.hpp"
#include "myoscale/crossbridge/huxley.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::crossbridge;

G3Form parse_g3_form(const std::string& s) {
    if (s == "linear") return G3Form::Linear;
    if (s == "proportional") return G3Form::Proportional;
    throw InputError("g3_form must be 'linear' or 'proportional', got '" + s + "'");
}

Coupling parse_coupling(const std::string& s) {
    if (s == "strong") return Coupling::Strong;
    if (s == "loose") return Coupling::Loose;
    throw InputError("coupling must be 'strong' or 'loose', got '" + s + "'");
}

std::vector<double> to_vector(const ArrayD& a, const char* name) {
    const Index n = require_1d(a, name);
    return std::vector<double>(a.data(), a.data() + n);
}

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
    d["divergence_step"] = r.divergence_step;
    d["stability_bound"] = r.stability_bound;
    d["above_bound"] = r.above_bound;
    return d;
}

Drive make_drive(const ArrayD& v, const ArrayD& alpha, double overlap) {
    Drive d;
    d.v = to_vector(v, "v");
    d.alpha = to_vector(alpha, "alpha");
    d.overlap = overlap;
    return d;
}

StepOptions make_steps(double dt, Index steps, bool allow_unstable, Index record_every) {
    StepOptions o;
    o.dt = dt;
    o.steps = steps;
    o.allow_unstable = allow_unstable;
    o.record_every = record_every;
    return o;
}

}  // namespace

void bind_crossbridge(py::module_& m) {
    py::class_<HuxleyParameters>(m, "HuxleyParametersCore",
                                 "Rate constants of SPEC.md §5.1 (C++ struct; build it via "
                                 "myoscale.crossbridge.HuxleyParameters)")
        .def(py::init([](double f1, double g1, double g2, double g3, double r, double f_prime, double g_prime,
                         const std::string& g3_form, const std::string& coupling, double huxley_C) {
                 HuxleyParameters p;
                 p.f1 = f1;
                 p.g1 = g1;
                 p.g2 = g2;
                 p.g3 = g3;
                 p.r = r;
                 p.f_prime = f_prime;
                 p.g_prime = g_prime;
                 p.g3_form = parse_g3_form(g3_form);
                 p.coupling = parse_coupling(coupling);
                 p.huxley_C = huxley_C;
                 validate(p);
                 return p;
             }),
             py::arg("f1") = 43.3, py::arg("g1") = 4.0, py::arg("g2") = 85.0, py::arg("g3") = 10.0,
             py::arg("r") = 1.0, py::arg("f_prime") = 0.0, py::arg("g_prime") = 0.0,
             py::arg("g3_form") = "linear", py::arg("coupling") = "strong", py::arg("huxley_C") = 1.0)
        .def_readonly("f1", &HuxleyParameters::f1)
        .def_readonly("g1", &HuxleyParameters::g1)
        .def_readonly("g2", &HuxleyParameters::g2)
        .def_readonly("g3", &HuxleyParameters::g3)
        .def_readonly("r", &HuxleyParameters::r)
        .def_readonly("f_prime", &HuxleyParameters::f_prime)
        .def_readonly("g_prime", &HuxleyParameters::g_prime)
        .def_readonly("huxley_C", &HuxleyParameters::huxley_C);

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
        [](const HuxleyParameters& p, double dx, double x_min, double x_max, ArrayD v, ArrayD alpha,
           double overlap, double dt, Index steps, bool allow_unstable, Index record_every, py::object n0) {
            const UniformGrid g = make_grid(dx, x_min, x_max);
            const Drive d = make_drive(v, alpha, overlap);
            const StepOptions o = make_steps(dt, steps, allow_unstable, record_every);
            VectorXd init = VectorXd::Zero(g.size());
            if (!n0.is_none()) {
                const ArrayD a = n0.cast<ArrayD>();
                const Index k = require_1d(a, "n0");
                init = Eigen::Map<const VectorXd>(a.data(), k);
            }
            HuxleyRun r;
            {
                py::gil_scoped_release nogil;
                r = solve_ftfs(p, g, d, o, init);
            }
            return run_to_dict(r);
        },
        py::arg("params"), py::arg("dx"), py::arg("x_min"), py::arg("x_max"), py::arg("v"), py::arg("alpha"),
        py::arg("overlap"), py::arg("dt"), py::arg("steps"), py::arg("allow_unstable"), py::arg("record_every"),
        py::arg("n0"), "FTFS upwind run (eq 4.5); see crossbridge/huxley.hpp.");
    m.def(
        "huxley_solve_characteristic",
        [](const HuxleyParameters& p, double dx, double x_min, double x_max, ArrayD v, ArrayD alpha,
           double overlap, double dt, Index steps, bool allow_unstable) {
            const UniformGrid g = make_grid(dx, x_min, x_max);
            const Drive d = make_drive(v, alpha, overlap);
            const StepOptions o = make_steps(dt, steps, allow_unstable, 0);
            HuxleyRun r;
            {
                py::gil_scoped_release nogil;
                r = solve_characteristic(p, g, d, o);
            }
            return run_to_dict(r);
        },
        py::arg("params"), py::arg("dx"), py::arg("x_min"), py::arg("x_max"), py::arg("v"), py::arg("alpha"),
        py::arg("overlap"), py::arg("dt"), py::arg("steps"), py::arg("allow_unstable"),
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
    m.def("huxley_gauss_exp_integral", &gauss_exp_integral, py::arg("beta"), "∫_0^1 exp(β(s²−1)) ds.");
}

}  // namespace myoscale::bindings
