// Bindings for core/: the exception hierarchy and the crossing detector.
#include "common.hpp"
#include "myoscale/core/crossings.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/core/memory.hpp"
#include "myoscale/core/parallel.hpp"
#include "myoscale/core/steps.hpp"
#include "myoscale/core/stream.hpp"
#include "struct_binding.hpp"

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


// ------------------------------------------------------------------ errors
// The Python classes are made here with two bases each (myoscale.Error and the
// matching builtin), which py::exception cannot do; the translator maps each
// C++ type to its class, most derived first.
struct ErrorClasses {
    py::object error, input, stability, memory, numerical, solver, inverted, interrupted;
};

ErrorClasses& error_classes() {
    static ErrorClasses* c = new ErrorClasses();  // leaked on purpose: lives as long as the interpreter
    return *c;
}

py::object make_class(py::module_& m, const char* name, py::tuple bases, const char* doc) {
    py::dict ns;
    ns["__doc__"] = doc;
    ns["__module__"] = "myoscale";
    py::object cls = py::module_::import("builtins").attr("type")(name, bases, ns);
    m.attr(name) = cls;
    return cls;
}

void bind_errors(py::module_& m) {
    auto& c = error_classes();
    auto b = [](PyObject* p) { return py::reinterpret_borrow<py::object>(p); };
    c.error = make_class(m, "Error", py::make_tuple(b(PyExc_Exception)),
                         "Base of every error myoscale raises on purpose (C++ or Python).");
    c.input = make_class(m, "InputError", py::make_tuple(c.error, b(PyExc_ValueError)),
                         "A bad argument: shape, type, range, non-finite value.");
    c.stability = make_class(m, "StabilityError", py::make_tuple(c.input),
                             "An explicit step above its stability bound.");
    c.memory = make_class(m, "MemoryBudgetError", py::make_tuple(c.input, b(PyExc_MemoryError)),
                          "A size that needs more memory than the budget (myoscale.set_memory_budget).");
    c.numerical = make_class(m, "NumericalError", py::make_tuple(c.error, b(PyExc_ArithmeticError)),
                             "A computed state turned non-finite.");
    c.solver = make_class(m, "SolverError", py::make_tuple(c.error, b(PyExc_RuntimeError)),
                          "An iteration did not converge.");
    c.inverted = make_class(m, "InvertedConfigurationError", py::make_tuple(c.solver),
                            "A configuration became inverted (det F <= 0).");
    c.interrupted = make_class(m, "Interrupted", py::make_tuple(b(PyExc_KeyboardInterrupt)),
                               "Ctrl-C stopped a long C++ loop; `result` holds the last complete state "
                               "where the run has one (else None).");
    c.interrupted.attr("result") = py::none();
    py::register_exception_translator([](std::exception_ptr p) {
        auto& c = error_classes();
        try {
            if (p) std::rethrow_exception(p);
        } catch (const InvertedConfigurationError& e) {
            PyErr_SetString(c.inverted.ptr(), e.what());
        } catch (const StabilityError& e) {
            PyErr_SetString(c.stability.ptr(), e.what());
        } catch (const MemoryBudgetError& e) {
            PyErr_SetString(c.memory.ptr(), e.what());
        } catch (const InputError& e) {
            PyErr_SetString(c.input.ptr(), e.what());
        } catch (const NumericalError& e) {
            PyErr_SetString(c.numerical.ptr(), e.what());
        } catch (const SolverError& e) {
            PyErr_SetString(c.solver.ptr(), e.what());
        } catch (const Interrupted& e) {
            clear_interrupt();
            PyErr_SetString(c.interrupted.ptr(), e.what());
        } catch (const Error& e) {
            PyErr_SetString(c.error.ptr(), e.what());
        } catch (const std::bad_alloc&) {
            PyErr_SetString(c.memory.ptr(),
                            "out of memory in the C++ core (std::bad_alloc); use a smaller size or "
                            "lower myoscale.set_memory_budget so that sizes are refused before they are allocated");
        }
    });
}

// -------------------------------------------------------------- interrupts
bool python_interrupt_hook() {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
        PyErr_Clear();  // the Interrupted raised by the translator replaces KeyboardInterrupt
        return true;
    }
    return false;
}

// -------------------------------------------------------- parameter tables
py::dict table_to_dict(const ParameterTable& t) {
    py::list params;
    for (const auto& p : t.parameters()) {
        py::dict d;
        d["name"] = p.name;
        d["unit"] = p.unit;
        d["description"] = p.description;
        d["source"] = p.source;
        d["default"] = p.has_default() ? py::object(py::float_(p.default_value)) : py::object(py::none());
        d["required_by"] = p.required_by;
        d["lower"] = p.range.lower;
        d["upper"] = p.range.upper;
        d["lower_inclusive"] = p.range.lower_inclusive;
        d["upper_inclusive"] = p.range.upper_inclusive;
        d["range"] = p.range_text();
        params.append(d);
    }
    py::list sets;
    for (const auto& s : t.sets()) {
        py::dict d;
        d["name"] = s.name;
        d["description"] = s.description;
        d["source"] = s.source;
        d["values"] = s.values;
        sets.append(d);
    }
    py::dict d;
    d["model"] = t.model();
    d["description"] = t.description();
    d["source"] = t.source();
    d["parameters"] = params;
    d["sets"] = sets;
    return d;
}

void bind_parameter_tables(py::module_& m) {
    m.def(
        "parameter_models",
        []() {
            std::vector<std::string> names;
            for (const auto* t : parameter_tables()) names.push_back(t->model());
            return names;
        },
        "Models with a parameter table (core/parameters.hpp), in registration order.");
    m.def(
        "parameter_table", [](const std::string& model) { return table_to_dict(parameter_table(model)); },
        py::arg("model"), "The parameter table of a model: parameters (unit, default, range, source) and named sets.");
    m.def(
        "resolve_parameters",
        [](const std::string& model, py::handle values) {
            const ParameterTable& t = parameter_table(model);
            return t.resolve(parameter_values_from(values, model));
        },
        py::arg("model"), py::arg("values"),
        "Complete, range-checked values of a model (defaults filled; unknown or missing names refused).");
}

}  // namespace

ParameterValues parameter_values_from(const py::handle& mapping, const std::string& model) {
    if (!py::isinstance<py::dict>(mapping) && !py::hasattr(mapping, "items"))
        throw InputError(model + " parameters must be a mapping of name -> number, got " +
                         detail::python_type_name(mapping));
    ParameterValues v;
    for (auto item : py::reinterpret_borrow<py::object>(mapping).attr("items")()) {
        auto kv = item.cast<py::tuple>();
        if (!py::isinstance<py::str>(kv[0]))
            throw InputError(model + " parameter names must be strings, got " + std::string(py::repr(kv[0])));
        const std::string name = py::str(kv[0]);
        v[name] = detail::cast_field<double>(kv[1], model + "." + name, "a number");
    }
    return v;
}


void bind_core(py::module_& m) {
    bind_errors(m);
    set_interrupt_hook(&python_interrupt_hook);
    bind_parameter_tables(m);

    m.def("memory_budget", &memory_budget_bytes, "The package-wide memory budget in bytes (core/memory.hpp).");
    m.def("set_memory_budget", &set_memory_budget_bytes, py::arg("bytes"),
          "Set the memory budget in bytes (0: the available memory).");
    m.def("available_memory", &available_memory_bytes, "Memory available to the process now, in bytes.");
    m.def("require_memory", &require_memory, py::arg("what"), py::arg("bytes"),
          "MemoryBudgetError naming `what` if `bytes` exceeds the budget.");
    m.def("max_threads", &max_threads, "The most threads any loop starts (requests above are capped).");
    m.def(
        "step_count", [](double duration, double dt, const std::string& what) { return step_count(duration, dt, what); },
        py::arg("duration"), py::arg("dt"), py::arg("what") = "t_end",
        "N = round(duration/dt), half away from zero (SPEC.md §0); InputError naming `what`.");
    m.def("_request_interrupt", &request_interrupt, "Set the interrupt flag (tests).");
    m.def("_clear_interrupt", &clear_interrupt, "Clear the interrupt flag (tests).");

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
