// Bindings for mechanics/linear_solvers: one class, LinearSolver, built by the
// factory from a kind and an options dict. Matrices arrive as CSR arrays
// (scipy.sparse.csr_matrix: indptr, indices, data) and are converted to CSC
// once per call (csc_from_csr checks the structure and finiteness).
#include "common.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"

namespace myoscale::bindings {

LinearSolverOptions linear_solver_options_from_dict(const py::dict& d) {
    LinearSolverOptions o;
    for (auto item : d) {
        const std::string key = py::str(item.first);
        const py::handle v = item.second;
        if (key == "symmetry") o.symmetry = v.cast<std::string>();
        else if (key == "symmetry_tol") o.symmetry_tol = v.cast<double>();
        else if (key == "pivot_tol") o.pivot_tol = v.cast<double>();
        else if (key == "backward_error_tol") o.backward_error_tol = v.cast<double>();
        else if (key == "refinement_steps") o.refinement_steps = v.cast<int>();
        else if (key == "max_factor_nnz") o.max_factor_nnz = v.cast<double>();
        else if (key == "sticky_fallback") o.sticky_fallback = v.cast<bool>();
        else if (key == "ordering") o.ordering = v.cast<std::string>();
        else if (key == "indefinite_fallback") o.indefinite_fallback = v.cast<std::string>();
        else if (key == "krylov_method") o.krylov_method = v.cast<std::string>();
        else if (key == "preconditioner") o.preconditioner = v.cast<std::string>();
        else if (key == "tol") o.tol = v.cast<double>();
        else if (key == "max_iterations") o.max_iterations = v.cast<Index>();
        else if (key == "gmres_restart") o.gmres_restart = v.cast<Index>();
        else if (key == "ilut_drop_tol") o.ilut_drop_tol = v.cast<double>();
        else if (key == "ilut_fill_factor") o.ilut_fill_factor = v.cast<int>();
        else throw InputError("unknown linear-solver option '" + key + "'");
    }
    return o;
}

namespace {


/// CSR arrays -> CSC matrix, after checking the array lengths against each other.
SparseMatrixCSC csc_from_arrays(Index n_rows, Index n_cols, const ArrayI& indptr, const ArrayI& indices,
                                const ArrayD& data) {
    if (n_rows < 0 || n_cols < 0) throw InputError("the matrix shape must be non-negative");
    if (indptr.ndim() != 1 || indptr.shape(0) != n_rows + 1)
        throw InputError("indptr must be 1D with n_rows + 1 = " + std::to_string(n_rows + 1) + " entries");
    const std::int64_t nnz = indptr.data()[n_rows];
    if (indices.ndim() != 1 || data.ndim() != 1 || indices.shape(0) != data.shape(0) || indices.shape(0) < nnz ||
        nnz < 0)
        throw InputError("indices and data must be 1D with indptr[-1] = " + std::to_string(nnz) + " entries");
    SparseMatrixCSC A;
    {
        py::gil_scoped_release nogil;
        A = csc_from_csr(n_rows, n_cols, indptr.data(), indices.data(), data.data());
    }
    return A;
}

py::dict info_dict(const LinearSolverInfo& i) {
    py::dict d;
    d["kind"] = i.kind;
    d["backend"] = i.backend;
    d["ordering"] = i.ordering;
    d["n"] = i.n;
    d["nnz"] = i.nnz;
    d["symmetric"] = i.symmetric;
    d["factor_nnz"] = i.factor_nnz;
    d["factor_memory_bytes"] = i.factor_memory_bytes;
    d["factor_flops"] = i.factor_flops;
    d["analyses"] = i.analyses;
    d["factorizations"] = i.factorizations;
    d["solves"] = i.solves;
    d["fallbacks"] = i.fallbacks;
    d["total_fallbacks"] = i.total_fallbacks;
    d["fallback_reason"] = i.fallback_reason;
    d["min_pivot_ratio"] = i.min_pivot_ratio;
    d["min_pivot_index"] = i.min_pivot_index;
    d["iterations"] = i.iterations;
    d["residual"] = i.residual;
    d["backward_error"] = i.backward_error;
    d["analyze_seconds"] = i.analyze_seconds;
    d["factorize_seconds"] = i.factorize_seconds;
    d["solve_seconds"] = i.solve_seconds;
    return d;
}

/// A binding of LinearSolver::analyze / factorize: CSR arrays -> CSC, then the call without the GIL.
template <void (LinearSolver::*Method)(const SparseMatrixCSC&)>
auto on_matrix() {
    return [](LinearSolver& s, Index n_rows, Index n_cols, ArrayI indptr, ArrayI indices, ArrayD data) {
        const SparseMatrixCSC A = csc_from_arrays(n_rows, n_cols, indptr, indices, data);
        py::gil_scoped_release nogil;
        (s.*Method)(A);
    };
}

}  // namespace

void bind_linear_solvers(py::module_& m) {
    py::class_<LinearSolver>(m, "LinearSolver",
                             "Sparse direct/iterative solver behind one interface (mechanics/linear_solvers.hpp).")
        .def(py::init([](const std::string& kind, const py::dict& options) {
                 return make_linear_solver(kind, linear_solver_options_from_dict(options));
             }),
             py::arg("kind"), py::arg("options"))
        .def("analyze", on_matrix<&LinearSolver::analyze>(), py::arg("n_rows"), py::arg("n_cols"), py::arg("indptr"),
             py::arg("indices"), py::arg("data"))
        .def("factorize", on_matrix<&LinearSolver::factorize>(), py::arg("n_rows"), py::arg("n_cols"),
             py::arg("indptr"), py::arg("indices"), py::arg("data"))
        .def(
            "solve",
            [](LinearSolver& s, ArrayD b) -> py::object {
                if (b.ndim() == 1) {
                    const Index n = require_1d(b, "b");
                    VectorXd rhs = Eigen::Map<const VectorXd>(b.data(), n);
                    VectorXd x;
                    {
                        py::gil_scoped_release nogil;
                        x = s.solve(rhs);
                    }
                    return to_numpy(x);
                }
                const Index n = require_2d(b, "b");
                const Index k = static_cast<Index>(b.shape(1));
                MatrixXd rhs = Eigen::Map<const RowMatrixXd>(b.data(), n, k);
                RowMatrixXd x;
                {
                    py::gil_scoped_release nogil;
                    x = s.solve_many(rhs);
                }
                return to_numpy(x);
            },
            py::arg("b"))
        .def("set_iterative_tolerance", &LinearSolver::set_iterative_tolerance, py::arg("tol"))
        .def_property_readonly("iterative", &LinearSolver::iterative)
        .def_property_readonly("name", &LinearSolver::name)
        .def("info", [](const LinearSolver& s) { return info_dict(s.info()); });
}

}  // namespace myoscale::bindings
