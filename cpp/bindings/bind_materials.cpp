// Bindings for mechanics/materials (SPEC.md §6): the law registry (each law's
// parameter table is registered, so myoscale.Parameters("<law>") reads it),
// the Material interface evaluated over arrays of points, and label assignment.
// Python-side validation and result objects: python/myoscale/mechanics/materials.py.
#include <cmath>

#include "common.hpp"
#include "struct_binding.hpp"
#include "myoscale/mechanics/materials/registry.hpp"

namespace myoscale::bindings {

namespace {

using mechanics::Material;
using mechanics::MaterialAssignment;

py::dict law_to_dict(const mechanics::LawSpec& l) {
    py::dict d;
    d["name"] = l.name();
    d["uses_fibre"] = l.uses_fibre;
    d["uses_activation"] = l.uses_activation;
    return d;
}

/// Shapes of one evaluation call: F (n, 3, 3), N (n, 3) or None, alpha (n,) or None.
struct PointInput {
    ArrayD F;
    py::object N, alpha;
    ArrayD Na, aa;
    mechanics::PointArrays arrays;
};

PointInput point_input(ArrayD F, py::object N, py::object alpha) {
    PointInput in;
    in.F = F;
    if (F.ndim() != 3 || F.shape(1) != 3 || F.shape(2) != 3)
        throw InputError("F must have shape (n, 3, 3), got " + std::to_string(F.ndim()) + " dimensions");
    const Index n = static_cast<Index>(F.shape(0));
    in.arrays.F = in.F.data();
    in.arrays.n = n;
    if (!N.is_none()) {
        in.Na = N.cast<ArrayD>();
        if (require_2d(in.Na, "fibres", 3) != n)
            throw InputError("fibres must have one row per point (" + std::to_string(n) + "), got " +
                             std::to_string(in.Na.shape(0)));
        in.arrays.N = in.Na.data();
    }
    if (!alpha.is_none()) {
        in.aa = alpha.cast<ArrayD>();
        if (require_1d(in.aa, "activation") != n)
            throw InputError("activation must have one entry per point (" + std::to_string(n) + "), got " +
                             std::to_string(in.aa.shape(0)));
        in.arrays.alpha = in.aa.data();
    }
    return in;
}

/// Freshly allocated outputs: P, S, sigma (n, 3, 3), W (n,), A (n, 9, 9) if wanted.
struct PointOutput {
    py::array_t<double> P, S, sigma, W, A;
    mechanics::ResponseArrays arrays;
};

PointOutput point_output(Index n, bool tangent, bool extras) {
    PointOutput out;
    const auto sn = static_cast<py::ssize_t>(n);
    out.P = py::array_t<double>({sn, py::ssize_t(3), py::ssize_t(3)});
    out.arrays.P = out.P.mutable_data();
    if (extras) {
        out.S = py::array_t<double>({sn, py::ssize_t(3), py::ssize_t(3)});
        out.sigma = py::array_t<double>({sn, py::ssize_t(3), py::ssize_t(3)});
        out.W = py::array_t<double>(sn);
        out.arrays.S = out.S.mutable_data();
        out.arrays.sigma = out.sigma.mutable_data();
        out.arrays.W = out.W.mutable_data();
    }
    if (tangent) {
        out.A = py::array_t<double>({sn, py::ssize_t(9), py::ssize_t(9)});
        out.arrays.A = out.A.mutable_data();
    }
    return out;
}

py::dict output_dict(const PointOutput& o, bool tangent, bool extras) {
    py::dict d;
    d["P"] = o.P;
    d["S"] = extras ? py::object(o.S) : py::object(py::none());
    d["sigma"] = extras ? py::object(o.sigma) : py::object(py::none());
    d["W"] = extras ? py::object(o.W) : py::object(py::none());
    d["A"] = tangent ? py::object(o.A) : py::object(py::none());
    return d;
}

std::shared_ptr<Material> mutable_ptr(std::shared_ptr<const Material> p) { return std::const_pointer_cast<Material>(p); }

}  // namespace

void bind_materials(py::module_& m) {
    mechanics::material_laws();  // registers the law tables
    m.def(
        "material_laws",
        [] {
            py::list out;
            for (const auto& l : mechanics::material_laws()) out.append(law_to_dict(l));
            return out;
        },
        "Every hyperelastic law: name (= its parameter table, see parameter_table), uses_fibre, uses_activation.");

    py::class_<Material, std::shared_ptr<Material>>(m, "Material",
                                                    "A hyperelastic law with fixed parameters (SPEC.md §6).")
        .def_property_readonly("law", &Material::law)
        .def_property_readonly("parameters", &Material::parameters)
        .def_property_readonly("uses_fibre", &Material::uses_fibre)
        .def_property_readonly("uses_activation", &Material::uses_activation)
        .def_property_readonly("shear_modulus", &Material::shear_modulus)
        .def_property_readonly("bulk_modulus", &Material::bulk_modulus)
        .def(
            "evaluate",
            [](const Material& law, ArrayD F, py::object N, py::object alpha, bool tangent, int threads, bool extras) {
                PointInput in = point_input(F, N, alpha);
                PointOutput out = point_output(in.arrays.n, tangent, extras);
                {
                    py::gil_scoped_release nogil;
                    mechanics::evaluate_points(law, in.arrays, out.arrays, threads);
                }
                return output_dict(out, tangent, extras);
            },
            py::arg("F"), py::arg("fibres"), py::arg("activation"), py::arg("tangent"), py::arg("threads") = 0,
            py::arg("extras") = true,
            "P (n,3,3), A (n,9,9: row 3i+J, column 3k+L) and, with extras, S, sigma (n,3,3), W (n,) at n points.");

    m.def(
        "make_material",
        [](const std::string& law, py::handle values) {
            return mutable_ptr(mechanics::make_material(law, parameter_values_from(values, law)));
        },
        py::arg("law"), py::arg("values"), "Build a law from its name and parameter values.");
    m.def(
        "make_named_material",
        [](const std::string& set, py::handle overrides) {
            const std::string& law = mechanics::named_parameter_set(set).model;
            return mutable_ptr(mechanics::make_named_material(set, parameter_values_from(overrides, law)));
        },
        py::arg("name"), py::arg("overrides"), "Build a named parameter set, with optional overrides.");

    py::class_<MaterialAssignment>(m, "MaterialAssignment", "Per-node materials through labels (label -> law).")
        .def(py::init<>())
        .def(
            "assign",
            [](MaterialAssignment& a, std::int64_t label, std::shared_ptr<Material> law) { a.assign(label, law); },
            py::arg("label"), py::arg("material"))
        .def("labels", &MaterialAssignment::labels)
        .def("has", &MaterialAssignment::has, py::arg("label"))
        .def(
            "material",
            [](const MaterialAssignment& a, std::int64_t label) { return mutable_ptr(a.shared_material(label)); },
            py::arg("label"))
        .def_property_readonly("max_shear_modulus", &MaterialAssignment::max_shear_modulus)
        .def_property_readonly("max_bulk_modulus", &MaterialAssignment::max_bulk_modulus)
        .def(
            "check_points",
            [](const MaterialAssignment& a, ArrayI labels, py::object fibres, py::object activation) {
                const Index n = labels.ndim() == 1 ? static_cast<Index>(labels.shape(0)) : -1;
                if (n < 0) throw InputError("labels must be a 1D integer array");
                ArrayD N, alpha;
                if (!fibres.is_none()) {
                    N = fibres.cast<ArrayD>();
                    if (require_2d(N, "fibres", 3) != n)
                        throw InputError("fibres must have one row per label (" + std::to_string(n) + ")");
                }
                if (!activation.is_none()) {
                    alpha = activation.cast<ArrayD>();
                    if (require_1d(alpha, "activation") != n)
                        throw InputError("activation must have one entry per label (" + std::to_string(n) + ")");
                }
                a.check_points(labels.data(), n, fibres.is_none() ? nullptr : N.data(),
                               activation.is_none() ? nullptr : alpha.data());
            },
            py::arg("labels"), py::arg("fibres"), py::arg("activation"),
            "Check labels, fibres and activation as evaluate() would, without evaluating (InputError).")
        .def(
            "evaluate",
            [](const MaterialAssignment& a, ArrayI labels, ArrayD F, py::object N, py::object alpha, bool tangent,
               int threads, bool extras) {
                PointInput in = point_input(F, N, alpha);
                if (labels.ndim() != 1 || static_cast<Index>(labels.shape(0)) != in.arrays.n)
                    throw InputError("labels must be a 1D array with one entry per point (" +
                                     std::to_string(in.arrays.n) + ")");
                PointOutput out = point_output(in.arrays.n, tangent, extras);
                {
                    py::gil_scoped_release nogil;
                    a.evaluate(labels.data(), in.arrays, out.arrays, threads);
                }
                return output_dict(out, tangent, extras);
            },
            py::arg("labels"), py::arg("F"), py::arg("fibres"), py::arg("activation"), py::arg("tangent"),
            py::arg("threads") = 0, py::arg("extras") = true, "Evaluate every point with the law of its label.");
}

}  // namespace myoscale::bindings
