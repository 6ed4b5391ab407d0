// Bindings for the nonlinear mechanics solver (SPEC.md §8): one class,
// MechanicsProblem, holding the SCNI model, the penalty boundary, the dead
// loads and the materials; it assembles R and K at a state and runs the
// Newton loop. Arrays arrive as CSR pieces and plain NumPy arrays (the Python
// layer, myoscale.mechanics.solver, has checked shapes and given clear messages).
#include "common.hpp"
#include "progress_binding.hpp"
#include "myoscale/mechanics/newton.hpp"

namespace myoscale::bindings {

namespace {
using namespace myoscale::mechanics;

meshfree::CsrRows csr_in(ArrayI indptr, ArrayI indices, ArrayD values, Index n_cols, int width, const char* name) {
    meshfree::CsrRows c;
    if (indptr.ndim() != 1 || indptr.shape(0) < 1) throw InputError(std::string(name) + ": bad indptr");
    c.n_rows = indptr.shape(0) - 1;
    c.n_cols = n_cols;
    c.width = width;
    c.indptr.assign(indptr.data(), indptr.data() + indptr.shape(0));
    c.indices.assign(indices.data(), indices.data() + indices.size());
    if (values.size() != static_cast<py::ssize_t>(c.indices.size()) * width)
        throw InputError(std::string(name) + ": values must have width entries per index");
    c.values.assign(values.data(), values.data() + values.size());
    if (c.indptr.back() != static_cast<std::int64_t>(c.indices.size()))
        throw InputError(std::string(name) + ": indptr[-1] must equal the number of indices");
    return c;
}

template <class T, class A>
std::vector<T> vec_in(const A& a) {
    return std::vector<T>(a.data(), a.data() + a.size());
}

py::dict csc_out(const SparseMatrixCSC& K) {
    py::dict d;
    const Index n = K.outerSize(), nnz = K.nonZeros();
    py::array_t<std::int64_t> ptr(n + 1), idx(nnz);
    py::array_t<double> val(nnz);
    for (Index i = 0; i <= n; ++i) ptr.mutable_data()[i] = K.outerIndexPtr()[i];
    for (Index i = 0; i < nnz; ++i) {
        idx.mutable_data()[i] = K.innerIndexPtr()[i];
        val.mutable_data()[i] = K.valuePtr()[i];
    }
    d["indptr"] = ptr;
    d["indices"] = idx;
    d["data"] = val;
    d["shape"] = py::make_tuple(K.rows(), K.cols());
    return d;
}

struct Problem {
    ScniModel model;
    PenaltyBoundary bc;
    MaterialAssignment materials;
    VectorXd f_ext;
    PressureLoad pressure;
    TangentPattern pattern;
};

VectorXd u_in(const Problem& p, ArrayD u) {
    if (u.size() != 3 * p.model.n_nodes()) throw InputError("u must have 3 n_nodes entries");
    return Eigen::Map<const VectorXd>(u.data(), u.size());
}
}  // namespace

void bind_mechanics(py::module_& m) {
    py::class_<Problem>(m, "MechanicsProblem", "Total-Lagrangian SCNI problem with penalty BCs (SPEC.md §8).")
        .def(py::init([](ArrayI g_ptr, ArrayI g_idx, ArrayD g_val, Index n_nodes, ArrayD volumes, ArrayI labels,
                         py::object fibres, py::object activation, const MaterialAssignment& materials,
                         ArrayI b_ptr, ArrayI b_idx, ArrayD b_val, ArrayD b_points, ArrayD b_areas,
                         py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> b_mask, ArrayD b_g,
                         double beta, ArrayD f_ext, py::object p_indptr, py::object p_indices, py::object p_values,
                         py::object p_normals, py::object p_weights, py::object p_pressure) {
                 auto p = std::make_unique<Problem>();
                 p->model.gradients = csr_in(g_ptr, g_idx, g_val, n_nodes, 3, "gradients");
                 p->model.volumes = vec_in<double>(volumes);
                 p->model.labels = vec_in<std::int64_t>(labels);
                 if (!fibres.is_none()) p->model.fibres = vec_in<double>(fibres.cast<ArrayD>());
                 if (!activation.is_none()) p->model.activation = vec_in<double>(activation.cast<ArrayD>());
                 p->materials = materials;
                 p->bc.psi = csr_in(b_ptr, b_idx, b_val, n_nodes, 1, "boundary psi");
                 p->bc.points = vec_in<double>(b_points);
                 p->bc.areas = vec_in<double>(b_areas);
                 p->bc.mask = vec_in<std::uint8_t>(b_mask);
                 p->bc.g = vec_in<double>(b_g);
                 p->bc.beta = beta;
                 p->f_ext = Eigen::Map<const VectorXd>(f_ext.data(), f_ext.size());
                 validate(p->model, p->materials);
                 validate(p->bc, n_nodes);
                 if (p->f_ext.size() != 3 * n_nodes) throw InputError("f_ext must have 3 n_nodes entries");
                 if (!p_indptr.is_none()) {  // follower pressure points (pressure.hpp)
                     p->pressure.shape = csr_in(p_indptr.cast<ArrayI>(), p_indices.cast<ArrayI>(),
                                                p_values.cast<ArrayD>(), n_nodes, 4, "pressure shape functions");
                     p->pressure.normals = vec_in<double>(p_normals.cast<ArrayD>());
                     p->pressure.weights = vec_in<double>(p_weights.cast<ArrayD>());
                     p->pressure.pressure = vec_in<double>(p_pressure.cast<ArrayD>());
                     validate(p->pressure, n_nodes);
                 }
                 p->pattern = system_pattern(p->model, p->bc, &p->pressure);
                 return p;
             }),
             py::arg("g_indptr"), py::arg("g_indices"), py::arg("g_values"), py::arg("n_nodes"), py::arg("volumes"),
             py::arg("labels"), py::arg("fibres"), py::arg("activation"), py::arg("materials"), py::arg("b_indptr"),
             py::arg("b_indices"), py::arg("b_values"), py::arg("b_points"), py::arg("b_areas"), py::arg("b_mask"),
             py::arg("b_g"), py::arg("beta"), py::arg("f_ext"), py::arg("p_indptr") = py::none(),
             py::arg("p_indices") = py::none(), py::arg("p_values") = py::none(), py::arg("p_normals") = py::none(),
             py::arg("p_weights") = py::none(), py::arg("p_pressure") = py::none())
        .def_property_readonly("tangent_nnz", [](const Problem& p) { return p.pattern.nnz(); })
        .def(
            "assemble",
            [](const Problem& p, ArrayD u, double load, bool tangent, int threads) {
                const VectorXd uu = u_in(p, u);
                SystemState s;
                {
                    py::gil_scoped_release nogil;
                    assemble_system(p.model, p.materials, p.bc, p.f_ext, p.pattern, uu, load, tangent, s, threads,
                                    &p.pressure);
                }
                py::dict d;
                d["R"] = to_numpy(s.R);
                d["f_pen"] = to_numpy(s.f_pen);
                d["f_ext"] = to_numpy(s.f_ext);
                d["energy"] = s.energy;
                if (tangent) d["K"] = csc_out(s.K);
                return d;
            },
            py::arg("u"), py::arg("load"), py::arg("tangent") = true, py::arg("threads") = 0)
        .def(
            "cauchy",
            [](const Problem& p, ArrayD u, double load, int threads) {
                const auto s = cell_cauchy_stress(p.model, p.materials, u_in(p, u), load, threads);
                return to_numpy(s);
            },
            py::arg("u"), py::arg("load"), py::arg("threads") = 0)
        .def(
            "deformation_gradients",
            [](const Problem& p, ArrayD u) { return to_numpy(smoothed_deformation_gradients(p.model.gradients, u_in(p, u))); },
            py::arg("u"))
        .def(
            "reaction",
            [](const Problem& p, ArrayD u, double load, ArrayI points) {
                const Vec3 r = penalty_reaction(p.bc, u_in(p, u), load, vec_in<std::int64_t>(points));
                return py::make_tuple(r[0], r[1], r[2]);
            },
            py::arg("u"), py::arg("load"), py::arg("points"))
        .def("check_rigid_body_modes", [](const Problem& p) { check_rigid_body_modes(p.bc); })
        .def(
            "solve",
            [](const Problem& p, const std::vector<std::vector<std::int64_t>>& sets, int load_steps, int max_iterations,
               double tol_R, double tol_u, int max_cutbacks, double spacing, const std::string& linear_solver,
               int threads, bool store_states, py::object progress, const std::string& line_search, int line_search_max,
               const py::object& solver_options) {
                NewtonOptions o;
                o.load_steps = load_steps;
                o.max_iterations = max_iterations;
                o.tol_R = tol_R;
                o.tol_u = tol_u;
                o.max_cutbacks = max_cutbacks;
                o.spacing = spacing;
                o.linear_solver = linear_solver;
                if (!solver_options.is_none()) o.solver_options = linear_solver_options_from(solver_options);
                o.threads = threads;
                o.store_states = store_states;
                o.line_search = line_search;
                o.line_search_max = line_search_max;
                o.progress = progress_from(progress);
                NewtonResult r;
                {
                    py::gil_scoped_release nogil;
                    r = solve_newton(p.model, p.materials, p.bc, p.f_ext, sets, o, &p.pressure);
                }
                py::dict d;
                d["converged"] = r.converged;
                d["interrupted"] = r.interrupted;
                d["message"] = r.message;
                d["u"] = to_numpy(r.u);
                d["load"] = r.load;
                d["step_loads"] = to_numpy(r.step_loads);
                d["step_iterations"] = to_numpy(r.step_iterations);
                const Index ns = static_cast<Index>(r.states.size()), n = r.u.size();
                py::array_t<double> states({static_cast<py::ssize_t>(ns), static_cast<py::ssize_t>(n)});
                for (Index s = 0; s < ns; ++s) std::copy(r.states[s].data(), r.states[s].data() + n, states.mutable_data() + s * n);
                d["states"] = states;
                d["reactions"] = to_numpy(r.reactions);
                const Index nh = static_cast<Index>(r.history.size());
                py::array_t<double> hist({static_cast<py::ssize_t>(nh), static_cast<py::ssize_t>(7)});
                for (Index h = 0; h < nh; ++h) {
                    const auto& e = r.history[h];
                    double* row = hist.mutable_data() + 7 * h;
                    row[0] = e.step; row[1] = e.load; row[2] = e.iteration;
                    row[3] = e.residual; row[4] = e.f_ref; row[5] = e.increment; row[6] = e.step_factor;
                }
                d["history"] = hist;
                d["cutbacks"] = r.cutbacks;
                d["linear_backend"] = r.linear_backend;
                d["assembly_seconds"] = r.assembly_seconds;
                d["factorize_seconds"] = r.factorize_seconds;
                d["solve_seconds"] = r.solve_seconds;
                return d;
            },
            py::arg("reaction_sets"), py::arg("load_steps"), py::arg("max_iterations"), py::arg("tol_R"),
            py::arg("tol_u"), py::arg("max_cutbacks"), py::arg("spacing"), py::arg("linear_solver"),
            py::arg("threads"), py::arg("store_states"), py::arg("progress"), py::arg("line_search") = "safeguard",
            py::arg("line_search_max") = 6, py::arg("solver_options") = py::none());
}

}  // namespace myoscale::bindings
