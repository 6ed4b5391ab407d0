// Bindings for chemistry/: calcium kinetics and activation (SPEC.md §3) and
// motor units (§4, Fuglevand et al. 1993). The Python layer
// (myoscale.chemistry, myoscale.motor_units) validates and documents; these
// functions re-check what they rely on, so a direct call cannot crash.
#include "common.hpp"
#include "myoscale/chemistry/calcium.hpp"
#include "myoscale/chemistry/motor_units.hpp"
#include "myoscale/core/validate.hpp"

namespace myoscale::bindings {

namespace {

CalciumParameters calcium_params(const py::dict& d) {
    CalciumParameters p;
    p.tau1 = d["tau1"].cast<double>();
    p.tau2 = d["tau2"].cast<double>();
    p.r0 = d["r0"].cast<double>();
    p.ca_star = d["ca_star"].cast<double>();
    p.vm = d["vm"].cast<double>();
    p.km = d["km"].cast<double>();
    p.ca0 = d["ca0"].cast<double>();
    p.mu = d["mu"].cast<double>();
    validate(p);
    return p;
}

CalciumScheme calcium_scheme(const std::string& s) {
    if (s == "forward_euler") return CalciumScheme::ForwardEuler;
    if (s == "exact_release") return CalciumScheme::ExactRelease;
    throw InputError("scheme must be 'forward_euler' or 'exact_release', got '" + s + "'");
}

RecruitmentParameters recruitment_params(const py::dict& d) {
    RecruitmentParameters p;
    p.recruitment_range = d["recruitment_range"].cast<double>();
    p.min_firing_rate = d["min_firing_rate"].cast<double>();
    p.gain = d["gain"].cast<double>();
    p.peak_rate_first = d["peak_rate_first"].cast<double>();
    p.peak_rate_difference = d["peak_rate_difference"].cast<double>();
    validate(p);
    return p;
}

MuExponentConvention mu_convention(const std::string& s) {
    if (s == "n-1") return MuExponentConvention::NMinus1;
    if (s == "n") return MuExponentConvention::N;
    throw InputError("mu_exponent_convention must be 'n-1' or 'n', got '" + s + "'");
}

/// Elementwise map of a double array (any shape) through f.
template <class F>
py::array_t<double> map_array(const ArrayD& a, F f) {
    py::array_t<double> out(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
    const double* in = a.data();
    double* o = out.mutable_data();
    const py::ssize_t n = a.size();
    for (py::ssize_t i = 0; i < n; ++i) o[i] = f(in[i]);
    return out;
}

py::array_t<double> new_array(Index n) { return py::array_t<double>(static_cast<py::ssize_t>(n)); }

}  // namespace

void bind_chemistry(py::module_& m) {
    m.def("calcium_validate_parameters", [](const py::dict& d) { calcium_params(d); }, py::arg("params"),
          "Validate a §3.1 parameter dict (keys tau1, tau2, r0, ca_star, vm, km, ca0, mu); throws InputError.");

    m.def(
        "calcium_pulse",
        [](ArrayD t, double tau1, double tau2) {
            return map_array(t, [=](double s) { return calcium_pulse(s, tau1, tau2); });
        },
        py::arg("t"), py::arg("tau1"), py::arg("tau2"), "chi_hat(t) elementwise (SPEC.md §3.1).");

    m.def(
        "calcium_pulse_integral",
        [](ArrayD a, ArrayD b, double tau1, double tau2) {
            if (a.size() != b.size()) throw InputError("a and b must have the same size");
            py::array_t<double> out(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()));
            for (py::ssize_t i = 0; i < a.size(); ++i)
                out.mutable_data()[i] = calcium_pulse_integral(a.data()[i], b.data()[i], tau1, tau2);
            return out;
        },
        py::arg("a"), py::arg("b"), py::arg("tau1"), py::arg("tau2"), "Exact integral of chi_hat over [a, b].");

    m.def("calcium_pulse_peak_time", &calcium_pulse_peak_time, py::arg("tau1"), py::arg("tau2"));
    m.def("calcium_pulse_max", &calcium_pulse_max, py::arg("tau1"), py::arg("tau2"));

    m.def(
        "calcium_pulse_train",
        [](ArrayD t, ArrayI indptr, ArrayD times, double tau1, double tau2) {
            // chi at the sample times t for every node: (len(t), n_nodes) row-major.
            const Index nt = require_1d(t, "t");
            const Index n_nodes = static_cast<Index>(indptr.size()) - 1;
            ArrivalLists al{indptr.data(), times.data(), n_nodes};
            validate(al, static_cast<Index>(times.size()));
            py::array_t<double> out({static_cast<py::ssize_t>(nt), static_cast<py::ssize_t>(n_nodes)});
            double* o = out.mutable_data();
            for (Index k = 0; k < nt; ++k)
                for (Index j = 0; j < n_nodes; ++j)
                    o[k * n_nodes + j] = calcium_pulse_train(t.data()[k], times.data() + indptr.data()[j],
                                                             indptr.data()[j + 1] - indptr.data()[j], tau1, tau2);
            return out;
        },
        py::arg("t"), py::arg("indptr"), py::arg("times"), py::arg("tau1"), py::arg("tau2"),
        "chi(t) = sum_i chi_hat(t - t_i) per node (CSR arrival lists).");

    m.def(
        "calcium_activation",
        [](ArrayD ca, double mu) {
            require_positive("mu", mu);
            return map_array(ca, [=](double c) { return calcium_activation(c, mu); });
        },
        py::arg("ca"), py::arg("mu"), "alpha([Ca]) = [Ca]^2/([Ca]^2 + mu^2) elementwise.");

    m.def(
        "calcium_stability_bound",
        [](const py::dict& d, const std::string& scheme) {
            return calcium_stability_bound(calcium_params(d), calcium_scheme(scheme));
        },
        py::arg("params"), py::arg("scheme"));
    m.def(
        "calcium_positivity_bound", [](const py::dict& d) { return calcium_positivity_bound(calcium_params(d)); },
        py::arg("params"));

    m.def(
        "integrate_calcium",
        [](const py::dict& d, ArrayI indptr, ArrayD times, py::object ca0_obj, double t_start, double dt,
           Index n_steps, const std::string& scheme, bool allow_unstable, Index record_every, py::object window,
           int threads) {
            const CalciumParameters p = calcium_params(d);
            if (indptr.ndim() != 1 || indptr.size() < 2)
                throw InputError("indptr must be a 1D array with n_nodes + 1 >= 2 entries");
            require_1d(times, "times");
            const Index n_nodes = static_cast<Index>(indptr.size()) - 1;
            ArrivalLists al{indptr.data(), times.data(), n_nodes};
            ArrayD ca0;
            const double* ca0_ptr = nullptr;
            if (!ca0_obj.is_none()) {
                ca0 = ca0_obj.cast<ArrayD>();
                if (ca0.ndim() != 1 || static_cast<Index>(ca0.size()) != n_nodes)
                    throw InputError("ca0 must have one entry per node (" + std::to_string(n_nodes) + "), got " +
                                     std::to_string(ca0.size()));
                ca0_ptr = ca0.data();
            }
            CalciumRunOptions o;
            o.t_start = t_start;
            o.dt = dt;
            o.n_steps = n_steps;
            o.scheme = calcium_scheme(scheme);
            o.allow_unstable = allow_unstable;
            o.record_every = record_every;
            o.threads = threads;
            if (!window.is_none()) {
                auto w = window.cast<std::pair<double, double>>();
                o.has_window = true;
                o.window_lo = w.first;
                o.window_hi = w.second;
            }
            require_at_least("n_steps", n_steps, 1);
            require_at_least("record_every", record_every, 0);
            const Index n_rec = calcium_record_count(n_steps, record_every);
            py::array_t<double> history;
            CalciumOutputs out;
            if (n_rec > 0) {
                history = py::array_t<double>({static_cast<py::ssize_t>(n_rec), static_cast<py::ssize_t>(n_nodes)});
                out.history = history.mutable_data();
            }
            auto final_ca = new_array(n_nodes);
            out.final_ca = final_ca.mutable_data();
            py::dict stats;
            std::vector<py::array_t<double>> st;
            if (o.has_window) {
                for (int q = 0; q < 6; ++q) st.push_back(new_array(n_nodes));
                out.mean_ca = st[0].mutable_data();
                out.min_ca = st[1].mutable_data();
                out.max_ca = st[2].mutable_data();
                out.mean_alpha = st[3].mutable_data();
                out.min_alpha = st[4].mutable_data();
                out.max_alpha = st[5].mutable_data();
            }
            CalciumRunInfo info;
            {
                py::gil_scoped_release nogil;
                info = integrate_calcium(p, al, ca0_ptr, o, out);
            }
            py::dict r;
            r["steps_done"] = info.steps_done;
            r["diverged_step"] = info.diverged_step;
            r["diverged_node"] = info.diverged_node;
            r["window_samples"] = info.window_samples;
            r["final_ca"] = final_ca;
            if (n_rec > 0) {
                // Keep only the rows of finite states (an unstable run may stop early).
                py::slice rows(0, static_cast<py::ssize_t>(info.records_written), 1);
                r["history"] = history[rows];
            } else {
                r["history"] = py::none();
            }
            if (o.has_window && info.window_samples > 0) {
                const char* names[6] = {"mean_ca", "min_ca", "max_ca", "mean_alpha", "min_alpha", "max_alpha"};
                for (int q = 0; q < 6; ++q) stats[names[q]] = st[static_cast<size_t>(q)];
                r["stats"] = stats;
            } else {
                r["stats"] = py::none();
            }
            return r;
        },
        py::arg("params"), py::arg("indptr"), py::arg("times"), py::arg("ca0"), py::arg("t_start"), py::arg("dt"),
        py::arg("n_steps"), py::arg("scheme"), py::arg("allow_unstable"), py::arg("record_every"),
        py::arg("window"), py::arg("threads") = 0,
        "Integrate SPEC.md §3 for every node (CSR arrival lists); see chemistry/calcium.hpp.");

    m.def(
        "motor_unit_fibre_counts",
        [](double a, Index n, double R, const std::string& conv) {
            return to_numpy(motor_unit_fibre_counts(a, n, R, mu_convention(conv)));
        },
        py::arg("a"), py::arg("n"), py::arg("R"), py::arg("convention"), "y_i of SPEC.md §4.");

    m.def("recruitment_validate_parameters", [](const py::dict& d) { recruitment_params(d); }, py::arg("params"));

    m.def(
        "recruitment_thresholds",
        [](Index n, double rr) { return to_numpy(recruitment_thresholds(n, rr)); }, py::arg("n_units"),
        py::arg("recruitment_range"), "RTE_i = exp(ln(RR) i/n), i = 1..n (Fuglevand et al. 1993).");

    m.def(
        "motor_unit_firing_rates",
        [](ArrayD drive, Index n_units, const py::dict& d) {
            // (len(drive), n_units) rates in Hz.
            const RecruitmentParameters p = recruitment_params(d);
            const Index nd = require_1d(drive, "drive");
            require_all_finite("drive", Eigen::Map<const VectorXd>(drive.data(), nd));
            const auto rte = recruitment_thresholds(n_units, p.recruitment_range);
            py::array_t<double> out({static_cast<py::ssize_t>(nd), static_cast<py::ssize_t>(n_units)});
            for (Index k = 0; k < nd; ++k)
                for (Index i = 0; i < n_units; ++i)
                    out.mutable_data()[k * n_units + i] =
                        firing_rate(drive.data()[k], rte[static_cast<size_t>(i)], rte.back(), p);
            return out;
        },
        py::arg("drive"), py::arg("n_units"), py::arg("params"));

    m.def(
        "motor_unit_spike_trains",
        [](ArrayD t, ArrayD drive, Index n_units, const py::dict& d, double cv, std::uint64_t seed) {
            const RecruitmentParameters p = recruitment_params(d);
            const Index n = require_1d(t, "t");
            if (require_1d(drive, "drive") != n)
                throw InputError("drive must have one sample per time (" + std::to_string(n) + "), got " +
                                 std::to_string(drive.size()));
            SpikeTrains s;
            {
                py::gil_scoped_release nogil;
                s = motor_unit_spike_trains(t.data(), drive.data(), n, n_units, p, cv, seed);
            }
            return py::make_tuple(to_numpy(s.indptr), to_numpy(s.times));
        },
        py::arg("t"), py::arg("drive"), py::arg("n_units"), py::arg("params"), py::arg("cv"), py::arg("seed"),
        "Per-unit spike trains (CSR indptr, times) for a sampled drive E(t).");
}

}  // namespace myoscale::bindings
