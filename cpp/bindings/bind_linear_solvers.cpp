// Bindings for mechanics/linear_solvers: the options struct (LinearSolverOptions,
// bound with OptionsBinder: keyword construction, strict types; ranges are
// checked by the C++ validate() when a solver is made) and one class,
// LinearSolver, built by the factory from a kind and an options object.
// Matrices arrive as CSR arrays (scipy.sparse.csr_matrix: indptr, indices,
// data) and are converted to CSC once per call (csc_from_csr checks the
// structure and finiteness).
//
// One solver object may be shared by Python threads: every call releases the
// GIL and then holds the object's mutex, so calls on one object run one at a
// time (CHOLMOD's workspace is not reentrant) and never corrupt its state.
#include <mutex>

#include "common.hpp"
#include "myoscale/mechanics/linear_solvers.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

using mechanics::csc_from_csr;
using mechanics::LinearSolver;
using mechanics::LinearSolverInfo;
using mechanics::LinearSolverOptions;
using mechanics::make_linear_solver;

LinearSolverOptions linear_solver_options_from(py::handle options) {
    py::object cls = py::type::of<LinearSolverOptions>();
    if (py::isinstance(options, cls)) return options.cast<LinearSolverOptions>();
    if (py::isinstance<py::dict>(options))
        return cls(**py::reinterpret_borrow<py::dict>(options)).cast<LinearSolverOptions>();
    throw InputError("linear-solver options must be a LinearSolverOptions (myoscale.mechanics.linear_solvers."
                     "SolverOptions) or a dict of its fields, got " + detail::python_type_name(options));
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

/// A solver and the mutex that serializes its use (see the top of this file).
struct SolverHandle {
    std::unique_ptr<LinearSolver> solver;
    std::mutex mutex;
};

/// f(solver) without the GIL, holding the solver's mutex (the GIL is released
/// first, so a thread waiting for the mutex never blocks the interpreter).
template <class F>
auto locked(SolverHandle& h, F&& f) {
    py::gil_scoped_release nogil;
    std::lock_guard<std::mutex> lock(h.mutex);
    return f(*h.solver);
}

/// A binding of LinearSolver::analyze / factorize: CSR arrays -> CSC, then the call (locked, no GIL).
template <void (LinearSolver::*Method)(const SparseMatrixCSC&)>
auto on_matrix() {
    return [](SolverHandle& h, Index n_rows, Index n_cols, ArrayI indptr, ArrayI indices, ArrayD data) {
        const SparseMatrixCSC A = csc_from_arrays(n_rows, n_cols, indptr, indices, data);
        locked(h, [&](LinearSolver& s) { (s.*Method)(A); });
    };
}

void bind_options(py::module_& m) {
    using O = LinearSolverOptions;
    OptionsBinder<O>(m, "LinearSolverOptions",
                     "Tuning of every linear-solver backend (mechanics/linear_solvers.hpp); ranges are checked "
                     "when a solver is made.")
        .field("symmetry", &O::symmetry, "'detect', 'symmetric' (trust the caller) or 'general'")
        .field("symmetry_tol", &O::symmetry_tol, "|A - A^T| <= symmetry_tol max|A| counts as symmetric")
        .field("pivot_tol", &O::pivot_tol, "a pivot below pivot_tol times its column's largest entry is zero")
        .field("backward_error_tol", &O::backward_error_tol, "accepted normwise backward error of a direct solve")
        .field("refinement_steps", &O::refinement_steps, "iterative refinement steps at most, in [0, 100]")
        .field("max_factor_nnz", &O::max_factor_nnz, "'auto' uses Krylov above this predicted factor size (0: no limit)")
        .field("sticky_fallback", &O::sticky_fallback, "'auto' starts at the backend that worked last")
        .field("indefinite_fallback", &O::indefinite_fallback, "'umfpack' or 'ldlt' (then UMFPACK)")
        .field("apply_precision", &O::apply_precision,
               "'double' or 'single': the supernodal factor in float32 for the preconditioner apply only")
        .field("ordering", &O::ordering, "'default', 'amd', 'metis' or 'nesdis'")
        .field("krylov_method", &O::krylov_method, "'cg' (SPD only), 'bicgstab' or 'gmres'")
        .field("preconditioner", &O::preconditioner, "'ilut', 'ic', 'jacobi' or 'none'")
        .field("tol", &O::tol, "Krylov relative residual ||b - A x||_2 / ||b||_2")
        .field("max_iterations", &O::max_iterations, "Krylov iterations at most (>= 1)")
        .field("gmres_restart", &O::gmres_restart, "GMRES restart length (>= 1)")
        .field("ilut_drop_tol", &O::ilut_drop_tol, "ILUT drop tolerance (>= 0)")
        .field("ilut_fill_factor", &O::ilut_fill_factor, "ILUT fill bound (>= 1)")
        .cls()
        .def("validate", [](const O& o) { validate(o); }, "Range-check every field (InputError naming it).");
}

}  // namespace

void bind_linear_solvers(py::module_& m) {
    bind_options(m);
    py::class_<SolverHandle>(m, "LinearSolver",
                             "Sparse direct/iterative solver behind one interface (mechanics/linear_solvers.hpp); "
                             "calls on one object are serialized.")
        .def(py::init([](const std::string& kind, const LinearSolverOptions& options) {
                 auto h = std::make_unique<SolverHandle>();
                 h->solver = make_linear_solver(kind, options);
                 return h;
             }),
             py::arg("kind"), py::arg("options"))
        .def("analyze", on_matrix<&LinearSolver::analyze>(), py::arg("n_rows"), py::arg("n_cols"), py::arg("indptr"),
             py::arg("indices"), py::arg("data"))
        .def("factorize", on_matrix<&LinearSolver::factorize>(), py::arg("n_rows"), py::arg("n_cols"),
             py::arg("indptr"), py::arg("indices"), py::arg("data"))
        .def(
            "solve",
            [](SolverHandle& h, ArrayD b) -> py::object {
                if (b.ndim() == 1) {
                    const Index n = require_1d(b, "b");
                    VectorXd rhs = Eigen::Map<const VectorXd>(b.data(), n);
                    const VectorXd x = locked(h, [&](LinearSolver& s) { return s.solve(rhs); });
                    return to_numpy(x);
                }
                const Index n = require_2d(b, "b");
                const Index k = static_cast<Index>(b.shape(1));
                MatrixXd rhs = Eigen::Map<const RowMatrixXd>(b.data(), n, k);
                const RowMatrixXd x = locked(h, [&](LinearSolver& s) { return RowMatrixXd(s.solve_many(rhs)); });
                return to_numpy(x);
            },
            py::arg("b"))
        .def(
            "set_iterative_tolerance",
            [](SolverHandle& h, double tol) { locked(h, [&](LinearSolver& s) { s.set_iterative_tolerance(tol); }); },
            py::arg("tol"))
        .def_property_readonly("iterative",
                               [](SolverHandle& h) { return locked(h, [](LinearSolver& s) { return s.iterative(); }); })
        .def_property_readonly("name", [](SolverHandle& h) { return locked(h, [](LinearSolver& s) { return s.name(); }); })
        .def("info", [](SolverHandle& h) {
            const LinearSolverInfo i = locked(h, [](LinearSolver& s) { return s.info(); });
            return info_dict(i);
        });
}

}  // namespace myoscale::bindings
