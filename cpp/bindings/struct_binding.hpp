// One way to pass parameters and options across the binding (issue #11):
// plain C++ structs bound as Python classes with keyword construction.
//
//   bind_parameters(m, "FhnParameters", excitation::fhn_parameter_table());
//       -> _core.FhnParameters(c1=..., ...): fields from the model's
//          StructTable (core/parameters.hpp); construction fills defaults and
//          range-checks every value (one message format); the table is
//          registered, so _core.parameter_table("fhn") and the Python
//          myoscale.Parameters type read it.
//
//   OptionsBinder<excitation::CableOptions>(m, "CableOptions", "doc")
//       .field("dx", &CableOptions::dx, "spatial step (length)")
//       .choice("scheme", &CableOptions::scheme, {{"ftcs", CableScheme::Ftcs}, ...});
//       -> _core.CableOptions(dx=0.05, scheme="pc"): unknown names and wrong
//          types are InputErrors naming the option; ranges are the C++
//          validate()'s job (checked once, in C++).
//
// Both classes have keyword construction, attribute access, as_dict() and a
// repr; Python passes one such object to a binding, never a long argument list.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "myoscale/core/parameters.hpp"

namespace myoscale::bindings {

namespace detail {

inline std::string python_type_name(py::handle h) { return py::str(py::type::of(h).attr("__name__")); }

template <class S>
struct __attribute__((visibility("hidden"))) FieldTable {
    std::string class_name;
    std::vector<std::string> names;
    std::map<std::string, std::function<void(S&, py::handle)>> setters;
    std::map<std::string, std::function<py::object(const S&)>> getters;

    std::string names_text() const {
        std::string s;
        for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
        return s;
    }
    void set(S& s, const std::string& name, py::handle value) const {
        const auto it = setters.find(name);
        if (it == setters.end())
            throw InputError(class_name + " has no field '" + name + "'; its fields are: " + names_text());
        it->second(s, value);
    }
};

/// Cast with an InputError naming the field and the wanted type.
template <class T>
T cast_field(py::handle h, const std::string& where, const char* wanted) {
    // Strings are never numbers or sequences of numbers here.
    if (py::isinstance<py::str>(h) && !std::is_same<T, std::string>::value)
        throw InputError(where + " must be " + wanted + ", got str '" + std::string(py::str(h)) + "'");
    if (py::isinstance<py::bool_>(h) != std::is_same<T, bool>::value &&
        (std::is_arithmetic<T>::value || py::isinstance<py::bool_>(h)))
        throw InputError(where + " must be " + wanted + ", got " + python_type_name(h) + " " +
                         std::string(py::repr(h)));
    try {
        return h.cast<T>();
    } catch (const py::cast_error&) {
        throw InputError(where + " must be " + wanted + ", got " + python_type_name(h) + " " +
                         std::string(py::repr(h)));
    }
}

template <class T> constexpr const char* wanted_name() {
    if (std::is_same<T, bool>::value) return "a bool";
    if (std::is_integral<T>::value) return "an integer";
    if (std::is_floating_point<T>::value) return "a number";
    if (std::is_same<T, std::string>::value) return "a string";
    return "a sequence of numbers";
}

template <class S>
py::class_<S> keyword_class(py::module_& m, const char* name, const char* doc,
                            std::shared_ptr<FieldTable<S>> fields,
                            std::function<S(const py::kwargs&)> make) {
    py::class_<S> cls(m, name, doc);
    cls.def(py::init([make](const py::kwargs& kw) { return make(kw); }));
    cls.def("as_dict", [fields](const S& s) {
        py::dict d;
        for (const auto& n : fields->names) d[py::str(n)] = fields->getters.at(n)(s);
        return d;
    }, "The fields as a dict (name -> value).");
    cls.def("__repr__", [fields](const S& s) {
        std::string r = fields->class_name + "(";
        bool first = true;
        for (const auto& n : fields->names) {
            r += (first ? "" : ", ") + n + "=" + std::string(py::repr(fields->getters.at(n)(s)));
            first = false;
        }
        return r + ")";
    });
    cls.def("__eq__", [fields](const S& a, const S& b) {
        for (const auto& n : fields->names)
            if (!fields->getters.at(n)(a).equal(fields->getters.at(n)(b))) return false;
        return true;
    });
    cls.def("copy", [](const S& s) { return S(s); }, "A copy.");
    cls.def_property_readonly_static("field_names", [fields](py::object) { return fields->names; });
    return cls;
}

}  // namespace detail

/// Bind an options struct S (default-constructible) field by field.
template <class S>
class OptionsBinder {
public:
    OptionsBinder(py::module_& m, const char* name, const char* doc)
        : fields_(std::make_shared<detail::FieldTable<S>>()) {
        fields_->class_name = name;
        auto fields = fields_;
        cls_ = std::make_unique<py::class_<S>>(detail::keyword_class<S>(m, name, doc, fields_, [fields](const py::kwargs& kw) {
            S s{};
            for (const auto& kv : kw) fields->set(s, py::str(kv.first), kv.second);
            return s;
        }));
    }

    /// A plain field (number, integer, bool, string, vector of numbers).
    template <class T>
    OptionsBinder& field(const char* name, T S::*member, const char* doc) {
        const std::string where = fields_->class_name + "." + name;
        add(name, [member, where](S& s, py::handle h) { s.*member = detail::cast_field<T>(h, where, detail::wanted_name<T>()); },
            [member](const S& s) { return py::cast(s.*member); });
        cls_->def_property(
            name, [member](const S& s) { return s.*member; },
            [member, where](S& s, py::handle h) { s.*member = detail::cast_field<T>(h, where, detail::wanted_name<T>()); },
            doc);
        return *this;
    }

    /// An enum field given by name.
    template <class E>
    OptionsBinder& choice(const char* name, E S::*member, std::vector<std::pair<std::string, E>> names,
                          const char* doc) {
        const std::string where = fields_->class_name + "." + name;
        auto table = std::make_shared<std::vector<std::pair<std::string, E>>>(std::move(names));
        auto parse = [table, where](py::handle h) {
            std::string list;
            for (const auto& p : *table) list += (list.empty() ? "'" : ", '") + p.first + "'";
            if (!py::isinstance<py::str>(h))
                throw InputError(where + " must be one of " + list + "; got " + std::string(py::repr(h)));
            const std::string v = py::str(h);
            for (const auto& p : *table)
                if (p.first == v) return p.second;
            throw InputError(where + " must be one of " + list + "; got '" + v + "'");
        };
        auto show = [table](E e) {
            for (const auto& p : *table)
                if (p.second == e) return p.first;
            return std::string("?");
        };
        add(name, [member, parse](S& s, py::handle h) { s.*member = parse(h); },
            [member, show](const S& s) { return py::cast(show(s.*member)); });
        cls_->def_property(
            name, [member, show](const S& s) { return show(s.*member); },
            [member, parse](S& s, py::handle h) { s.*member = parse(h); }, doc);
        return *this;
    }

    /// A nested options struct (e.g. ImplicitSettings inside CableOptions);
    /// its class must be bound first. Accepts an instance or a dict of its fields.
    template <class T>
    OptionsBinder& nested(const char* name, T S::*member, const char* doc) {
        const std::string where = fields_->class_name + "." + name;
        auto set = [member, where](S& s, py::handle h) {
            if (py::isinstance<py::dict>(h)) {
                py::object cls = py::type::of<T>();
                s.*member = cls(**py::reinterpret_borrow<py::dict>(h)).template cast<T>();
                return;
            }
            s.*member = detail::cast_field<T>(h, where, "an options object or a dict of its fields");
        };
        add(name, set, [member](const S& s) { return py::cast(s.*member); });
        cls_->def_property(name, [member](const S& s) { return s.*member; }, set, doc);
        return *this;
    }

    py::class_<S>& cls() { return *cls_; }

private:
    void add(const char* name, std::function<void(S&, py::handle)> set, std::function<py::object(const S&)> get) {
        fields_->names.emplace_back(name);
        fields_->setters[name] = std::move(set);
        fields_->getters[name] = std::move(get);
    }
    std::shared_ptr<detail::FieldTable<S>> fields_;
    std::unique_ptr<py::class_<S>> cls_;
};

/// Values of a Python mapping (name -> number) for a table: InputError
/// naming the entry if a value is not a real number.
ParameterValues parameter_values_from(const py::handle& mapping, const std::string& model);

/// Bind the parameter struct S of a model from its StructTable, register the
/// table, and return the class (callers may add methods).
template <class S>
py::class_<S> bind_parameters(py::module_& m, const char* name, const StructTable<S>& table) {
    register_parameter_table(&table);
    auto fields = std::make_shared<detail::FieldTable<S>>();
    fields->class_name = name;
    const StructTable<S>* t = &table;
    for (std::size_t i = 0; i < table.members().size(); ++i) {
        const auto member = table.members()[i];
        const ParameterSpec* spec = &table.parameters()[i];
        fields->names.push_back(spec->name);
        fields->setters[spec->name] = [member, spec, t](S& s, py::handle h) {
            const double v = detail::cast_field<double>(h, t->model() + "." + spec->name, "a number");
            t->check(*spec, v);
            s.*member = v;
        };
        fields->getters[spec->name] = [member](const S& s) { return py::cast(s.*member); };
    }
    py::class_<S> cls = detail::keyword_class<S>(m, name, table.description().c_str(), fields,
                                                 [t](const py::kwargs& kw) {
                                                     return t->from_values(parameter_values_from(kw, t->model()));
                                                 });
    for (std::size_t i = 0; i < table.members().size(); ++i) {
        const auto member = table.members()[i];
        const ParameterSpec& spec = table.parameters()[i];
        const std::string doc = spec.description + " [" + spec.unit + "], in " + spec.range_text() +
                                (spec.source.empty() ? "" : "; " + spec.source);
        auto set = fields->setters[spec.name];
        cls.def_property(
            spec.name.c_str(), [member](const S& s) { return s.*member; }, [set](S& s, py::handle h) { set(s, h); },
            doc.c_str());
    }
    cls.def_property_readonly_static("model", [t](py::object) { return t->model(); });
    cls.def_static(
        "named_set", [t](const std::string& set) { return t->from_set(set); }, py::arg("name"),
        "The named parameter set of this model (SPEC.md tables).");
    cls.def("validate", [t](const S& s) { t->validate(s); }, "Range-check every field (InputError).");
    return cls;
}

}  // namespace myoscale::bindings
