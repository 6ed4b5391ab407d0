// Bindings for core/: the exception hierarchy and the crossing detector.
#include "common.hpp"
#include "myoscale/core/crossings.hpp"
#include "myoscale/core/stream.hpp"

namespace myoscale::bindings {

namespace {

CrossingOptions make_options(double level, const std::string& direction, bool interpolate,
                             py::object rearm_level, double refractory, Index max_events) {
    CrossingOptions o;
    o.level = level;
    if (direction == "down")
        o.direction = CrossingDirection::Down;
    else if (direction == "up")
        o.direction = CrossingDirection::Up;
    else
        throw InputError("direction must be 'up' or 'down', got '" + direction + "'");
    o.interpolate = interpolate;
    if (!rearm_level.is_none()) {
        o.has_rearm_level = true;
        o.rearm_level = rearm_level.cast<double>();
    }
    o.refractory = refractory;
    o.max_events = max_events;
    validate(o);
    return o;
}

}  // namespace

void bind_core(py::module_& m) {
    // Base classes first: pybind11 tries translators newest first, so each
    // derived type must be registered after its base.
    static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
    static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
    static py::exception<NumericalError> numerical_error(m, "NumericalError", PyExc_ArithmeticError);
    static py::exception<SolverError> solver_error(m, "SolverError", PyExc_RuntimeError);
    static py::exception<StabilityError> stability_error(m, "StabilityError", input_error.ptr());
    static py::exception<InvertedConfigurationError> inverted(m, "InvertedConfigurationError",
                                                              solver_error.ptr());
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const InvertedConfigurationError& e) {
            py::set_error(inverted, e.what());
        } catch (const StabilityError& e) {
            py::set_error(stability_error, e.what());
        } catch (const InputError& e) {
            py::set_error(input_error, e.what());
        } catch (const NumericalError& e) {
            py::set_error(numerical_error, e.what());
        } catch (const SolverError& e) {
            py::set_error(solver_error, e.what());
        } catch (const Error& e) {
            py::set_error(error, e.what());
        }
    });

    m.def(
        "detect_crossings",
        [](ArrayD s, ArrayD y, double level, const std::string& direction, bool interpolate,
           py::object rearm_level, double refractory, Index max_events) {
            const Index n = require_1d(s, "s");
            if (y.ndim() == 1) {
                if (require_1d(y, "y") != n)
                    throw InputError("y must have the same length as s (" + std::to_string(n) + "), got " +
                                     std::to_string(y.shape(0)));
                const auto opt = make_options(level, direction, interpolate, rearm_level, refractory, max_events);
                std::vector<double> out;
                {
                    py::gil_scoped_release nogil;
                    out = detect_crossings(s.data(), y.data(), n, opt);
                }
                return py::object(to_numpy(out));
            }
            if (require_2d(y, "y") != n)
                throw InputError("y must have one row per sample (" + std::to_string(n) + "), got " +
                                 std::to_string(y.shape(0)));
            const auto opt = make_options(level, direction, interpolate, rearm_level, refractory, max_events);
            RaggedTimes r;
            {
                py::gil_scoped_release nogil;
                r = detect_crossings_columns(s.data(), y.data(), n, static_cast<Index>(y.shape(1)), opt);
            }
            return py::object(py::make_tuple(to_numpy(r.indptr), to_numpy(r.values)));
        },
        py::arg("s"), py::arg("y"), py::arg("level"), py::arg("direction"), py::arg("interpolate"),
        py::arg("rearm_level"), py::arg("refractory"), py::arg("max_events"),
        "Crossings of y (1D, or 2D with one column per signal) sampled at s; see core/crossings.hpp.");

    m.def(
        "stream_bandwidth",
        [](Index n, int repeats, int threads) {
            StreamResult r;
            {
                py::gil_scoped_release nogil;
                r = stream_bandwidth(n, repeats, threads);
            }
            py::dict d;
            d["copy_gbs"] = r.copy_gbs;
            d["triad_gbs"] = r.triad_gbs;
            d["n"] = r.n;
            return d;
        },
        py::arg("n"), py::arg("repeats") = 5, py::arg("threads") = 1,
        "STREAM-like copy/triad bandwidth in GB/s over three arrays of n doubles (benchmark bound).");
}

}  // namespace myoscale::bindings
