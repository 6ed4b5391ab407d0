// Bindings for chemistry/: calcium kinetics and activation (SPEC.md §3) and
// motor units (§4, Fuglevand et al. 1993). Parameters cross as the
// table-bound structs (CalciumParameters, RecruitmentParameters), the run
// options as CalciumRunOptions; the Python layer (myoscale.chemistry,
// myoscale.motor_units) checks types and shapes, C++ checks ranges.
#include "common.hpp"
#include "myoscale/chemistry/calcium.hpp"
#include "myoscale/chemistry/motor_units.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/validate.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::chemistry;

MuExponentConvention mu_convention(const std::string& s) {
    if (s == "n-1") return MuExponentConvention::NMinus1;
    if (s == "n") return MuExponentConvention::N;
    throw InputError("mu_exponent_convention must be 'n-1' or 'n', got '" + s + "'");
}

CalciumScheme calcium_scheme(const std::string& s) {
    if (s == "forward_euler") return CalciumScheme::ForwardEuler;
    if (s == "exact_release") return CalciumScheme::ExactRelease;
    throw InputError("scheme must be 'forward_euler' or 'exact_release', got '" + s + "'");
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

ArrivalLists arrival_lists(const ArrayI& indptr, const ArrayD& times) {
    if (indptr.ndim() != 1 || indptr.size() < 2)
        throw InputError("indptr must be a 1D array with n_nodes + 1 >= 2 entries");
    require_1d(times, "times");
    ArrivalLists al{indptr.data(), times.data(), static_cast<Index>(indptr.size()) - 1,
                    static_cast<Index>(times.size())};
    validate(al);
    return al;
}

}  // namespace

void bind_chemistry(py::module_& m) {
    bind_parameters(m, "CalciumParameters", calcium_parameter_table());
    bind_parameters(m, "RecruitmentParameters", recruitment_parameter_table());
    bind_parameters(m, "FibreCountParameters", fibre_count_parameter_table());
    m.def("calcium_validate_parameters", [](const CalciumParameters& p) { validate(p); }, py::arg("params"),
          "Table ranges plus tau1 != tau2 and ca0 <= ca_star (InputError).");
    m.def("recruitment_validate_parameters", [](const RecruitmentParameters& p) { validate(p); },
          py::arg("params"), "Table ranges plus PFR1 - PFRD >= MFR (InputError).");

    OptionsBinder<CalciumRunOptions>(m, "CalciumRunOptions", "Options of one calcium run (chemistry/calcium.hpp).")
        .field("t_start", &CalciumRunOptions::t_start, "t_0 [s]; t_n = t_0 + n dt")
        .field("dt", &CalciumRunOptions::dt, "step [s]")
        .field("n_steps", &CalciumRunOptions::n_steps, "N = round(T/dt) (SPEC.md §0)")
        .choice("scheme", &CalciumRunOptions::scheme,
                {{"forward_euler", CalciumScheme::ForwardEuler}, {"exact_release", CalciumScheme::ExactRelease}},
                "SPEC.md §3.2 forward Euler or §3.3 exact release")
        .field("allow_unstable", &CalciumRunOptions::allow_unstable, "run above the stability bound")
        .field("record_every", &CalciumRunOptions::record_every, "> 0: store [Ca] at n = 0, k, 2k, ...")
        .field("has_window", &CalciumRunOptions::has_window, "accumulate statistics over [window_lo, window_hi]")
        .field("window_lo", &CalciumRunOptions::window_lo, "window start [s]")
        .field("window_hi", &CalciumRunOptions::window_hi, "window end [s]")
        .field("threads", &CalciumRunOptions::threads, "OpenMP threads (0: all; capped at the machine's)");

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
            const ArrivalLists al = arrival_lists(indptr, times);
            const Index n_nodes = al.n_nodes;
            require_memory("pulse train of " + std::to_string(nt) + " samples x " + std::to_string(n_nodes) + " nodes",
                           8.0 * static_cast<double>(nt) * static_cast<double>(n_nodes));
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
        [](const CalciumParameters& p, const std::string& scheme) {
            return calcium_stability_bound(p, calcium_scheme(scheme));
        },
        py::arg("params"), py::arg("scheme"));
    m.def("calcium_positivity_bound", &calcium_positivity_bound, py::arg("params"));

    m.def(
        "integrate_calcium",
        [](const CalciumParameters& p, ArrayI indptr, ArrayD times, py::object ca0_obj,
           const CalciumRunOptions& o, py::object progress) {
            const ArrivalLists al = arrival_lists(indptr, times);
            const Index n_nodes = al.n_nodes;
            ArrayD ca0;
            const double* ca0_ptr = nullptr;
            if (!ca0_obj.is_none()) {
                ca0 = ca0_obj.cast<ArrayD>();
                if (ca0.ndim() != 1 || static_cast<Index>(ca0.size()) != n_nodes)
                    throw InputError("ca0 must have one entry per node (" + std::to_string(n_nodes) + "), got " +
                                     std::to_string(ca0.size()));
                ca0_ptr = ca0.data();
            }
            validate(o);
            require_memory("calcium run of " + std::to_string(o.n_steps) + " steps on " + std::to_string(n_nodes) +
                               " nodes" + (o.record_every > 0 ? " recording every " + std::to_string(o.record_every) +
                                                                    " steps"
                                                              : std::string()),
                           calcium_output_bytes(n_nodes, al.n_times, o));
            const Index n_rec = calcium_record_count(o.n_steps, o.record_every);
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
            const ProgressFn fn = progress_from(progress);
            CalciumRunInfo info;
            {
                py::gil_scoped_release nogil;
                info = integrate_calcium(p, al, ca0_ptr, o, out, fn);
            }
            if (info.interrupted) clear_interrupt();
            py::dict r;
            r["steps_done"] = info.steps_done;
            r["diverged_at_step"] = info.diverged_at_step;
            r["diverged_node"] = info.diverged_node;
            r["window_samples"] = info.window_samples;
            r["interrupted"] = info.interrupted;
            r["final_ca"] = final_ca;
            if (n_rec > 0) {
                // Keep only the rows of computed states (an unstable or interrupted run stops early).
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
        py::arg("params"), py::arg("indptr"), py::arg("times"), py::arg("ca0"), py::arg("options"),
        py::arg("progress") = py::none(),
        "Integrate SPEC.md §3 for every node (CSR arrival lists); see chemistry/calcium.hpp.");

    m.def(
        "motor_unit_fibre_counts",
        [](const FibreCountParameters& p, Index n, const std::string& conv) {
            return to_numpy(motor_unit_fibre_counts(p, n, mu_convention(conv)));
        },
        py::arg("params"), py::arg("n"), py::arg("convention"), "y_i of SPEC.md §4.");

    m.def(
        "recruitment_thresholds",
        [](Index n, double rr) { return to_numpy(recruitment_thresholds(n, rr)); }, py::arg("n_units"),
        py::arg("recruitment_range"), "RTE_i = exp(ln(RR) i/n), i = 1..n (Fuglevand et al. 1993).");

    m.def(
        "motor_unit_firing_rates",
        [](ArrayD drive, Index n_units, const RecruitmentParameters& p) {
            // (len(drive), n_units) rates in Hz.
            validate(p);
            const Index nd = require_1d(drive, "drive");
            require_all_finite("drive", Eigen::Map<const VectorXd>(drive.data(), nd));
            require_memory("firing rates of " + std::to_string(nd) + " drive values x " + std::to_string(n_units) +
                               " units",
                           8.0 * static_cast<double>(nd) * static_cast<double>(n_units));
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
        [](ArrayD t, ArrayD drive, Index n_units, const RecruitmentParameters& p, double cv, std::uint64_t seed) {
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
