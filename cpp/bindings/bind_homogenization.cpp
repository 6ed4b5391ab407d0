// Bindings for RVE homogenisation (SPEC.md §10; mechanics/homogenization.hpp): the volume
// averages P̄, F̄, the homogenised tangent A^h by the nine chi problems on the factored K_T,
// and the boundary form of the average deformation gradient (integration consistency).
// The Python layer (myoscale.rve) builds the RVE and checks shapes; C++ validates.

#include "common.hpp"
#include "struct_binding.hpp"
#include "myoscale/mechanics/homogenization.hpp"

namespace myoscale::bindings {

namespace {
using namespace myoscale::mechanics;

py::array_t<double> tensor_out(const double* v, int rows) {
    py::array_t<double> out({static_cast<py::ssize_t>(rows), static_cast<py::ssize_t>(rows)});
    std::copy(v, v + rows * rows, out.mutable_data());
    return out;
}
}  // namespace

void bind_homogenization(py::module_& m) {
    OptionsBinder<HomogenizationOptions>(m, "HomogenizationOptions",
                                         "RVE homogenisation options (mechanics/homogenization.hpp; SPEC.md §10).")
        .field("tangent", &HomogenizationOptions::tangent, "also compute A^h (nine chi problems, one factor)")
        .field("linear_solver", &HomogenizationOptions::linear_solver, "kind of K_T's solver: auto, cholmod, umfpack, ...")
        .field("threads", &HomogenizationOptions::threads, "OpenMP threads (0: all)");

    m.def(
        "homogenize",
        [](const MechanicsProblem& p, const ArrayD& u, double load, const HomogenizationOptions& options) {
            if (u.size() != 3 * p.n_nodes())
                throw InputError("u must have 3 n_nodes = " + std::to_string(3 * p.n_nodes()) + " entries, got " +
                                 std::to_string(u.size()));
            const VectorXd uu = Eigen::Map<const VectorXd>(u.data(), u.size());
            const std::vector<double> alpha = scaled_activation(p.model(), load);
            HomogenizedResponse r;
            {
                py::gil_scoped_release nogil;
                r = homogenize(p, uu, LoadPoint{load, alpha.empty() ? nullptr : &alpha}, options);
            }
            py::dict d;
            d["P"] = tensor_out(r.P.data(), 3);
            d["F"] = tensor_out(r.F.data(), 3);
            d["A"] = r.A.empty() ? py::object(py::none()) : py::object(tensor_out(r.A.data(), 9));
            d["volume"] = r.volume;
            d["linear_backend"] = r.linear_backend;
            d["stress_seconds"] = r.stress_seconds;
            d["assembly_seconds"] = r.assembly_seconds;
            d["factorize_seconds"] = r.factorize_seconds;
            d["solve_seconds"] = r.solve_seconds;
            return d;
        },
        py::arg("problem"), py::arg("u"), py::arg("load"), py::arg("options"),
        "P̄, F̄ (3x3) and A^h (9x9 or None) of an RVE at its equilibrium state u (SPEC.md §10).");

    m.def(
        "boundary_average_gradient",
        [](const py::tuple& psi, Index n_nodes, const ArrayD& weights, const ArrayD& normals, double volume,
           const ArrayD& u) {
            if (psi.size() != 3) throw InputError("psi: a CSR triple (indptr, indices, values) is needed");
            meshfree::CsrRows c;
            const auto indptr = psi[0].cast<ArrayI>();
            const auto indices = psi[1].cast<ArrayI>();
            const auto values = psi[2].cast<ArrayD>();
            c.n_rows = indptr.size() - 1;
            c.n_cols = n_nodes;
            c.width = 1;
            c.indptr.assign(indptr.data(), indptr.data() + indptr.size());
            c.indices.assign(indices.data(), indices.data() + indices.size());
            c.values.assign(values.data(), values.data() + values.size());
            if (c.n_rows < 0 || c.values.size() != c.indices.size() || c.indptr.front() != 0 ||
                c.indptr.back() != static_cast<std::int64_t>(c.indices.size()))
                throw InputError("psi: inconsistent CSR triple");
            for (auto col : c.indices)
                if (col < 0 || col >= n_nodes) throw InputError("psi: column index out of range");
            if (u.size() != 3 * n_nodes) throw InputError("u must have 3 n_nodes entries");
            const VectorXd uu = Eigen::Map<const VectorXd>(u.data(), u.size());
            const auto F = boundary_average_gradient(c, std::vector<double>(weights.data(), weights.data() + weights.size()),
                                                     std::vector<double>(normals.data(), normals.data() + normals.size()),
                                                     volume, uu);
            return tensor_out(F.data(), 3);
        },
        py::arg("psi"), py::arg("n_nodes"), py::arg("weights"), py::arg("normals"), py::arg("volume"), py::arg("u"),
        "I + (1/V) sum_q w_q u^h(x_q) (x) N_q: the boundary form of the average F (SPEC.md §10).");
}

}  // namespace myoscale::bindings
