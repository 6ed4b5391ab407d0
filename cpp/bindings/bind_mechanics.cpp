// Bindings for the nonlinear mechanics solver (SPEC.md §8; mechanics/problem.hpp,
// newton.hpp, sequence.hpp): MechanicsProblem (the discretization and its terms),
// NewtonOptions (an options struct), the quasi-static sequence and the builders.
// Sparse rows cross as CSR triples (indptr, indices, values); the Python layer
// (myoscale.mechanics.solver) checks shapes and gives clear messages, C++ validates.
#include "common.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/mechanics/sequence.hpp"

namespace myoscale::bindings {

namespace {
using namespace myoscale::mechanics;

meshfree::CsrRows csr_in(const py::tuple& t, Index n_cols, int width, const char* name) {
    if (t.size() != 3) throw InputError(std::string(name) + ": a CSR triple (indptr, indices, values) is needed");
    const auto indptr = t[0].cast<ArrayI>();
    const auto indices = t[1].cast<ArrayI>();
    const auto values = t[2].cast<ArrayD>();
    meshfree::CsrRows c;
    if (indptr.ndim() != 1 || indptr.shape(0) < 1) throw InputError(std::string(name) + ": bad indptr");
    c.n_rows = indptr.shape(0) - 1;
    c.n_cols = n_cols;
    c.width = width;
    c.indptr.assign(indptr.data(), indptr.data() + indptr.shape(0));
    c.indices.assign(indices.data(), indices.data() + indices.size());
    if (values.size() != static_cast<py::ssize_t>(c.indices.size()) * width)
        throw InputError(std::string(name) + ": values must have " + std::to_string(width) + " entries per index");
    c.values.assign(values.data(), values.data() + values.size());
    if (c.indptr.front() != 0 || c.indptr.back() != static_cast<std::int64_t>(c.indices.size()))
        throw InputError(std::string(name) + ": indptr must start at 0 and end at the number of indices");
    for (std::size_t r = 1; r < c.indptr.size(); ++r)
        if (c.indptr[r] < c.indptr[r - 1]) throw InputError(std::string(name) + ": indptr must not decrease");
    return c;
}

template <class T, class A>
std::vector<T> vec_in(const A& a) {
    return std::vector<T>(a.data(), a.data() + a.size());
}

std::vector<double> optional_vec(const py::object& o) {
    return o.is_none() ? std::vector<double>{} : vec_in<double>(o.cast<ArrayD>());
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

py::array_t<double> states_out(const std::vector<VectorXd>& states, Index n) {
    py::array_t<double> out({static_cast<py::ssize_t>(states.size()), static_cast<py::ssize_t>(n)});
    for (std::size_t s = 0; s < states.size(); ++s)
        std::copy(states[s].data(), states[s].data() + n, out.mutable_data() + s * n);
    return out;
}

py::array_t<double> history_out(const std::vector<NewtonRecord>& h) {
    py::array_t<double> out({static_cast<py::ssize_t>(h.size()), static_cast<py::ssize_t>(7)});
    for (std::size_t k = 0; k < h.size(); ++k) {
        const auto& e = h[k];
        double* row = out.mutable_data() + 7 * k;
        row[0] = e.step; row[1] = e.load; row[2] = e.iteration;
        row[3] = e.residual; row[4] = e.f_ref; row[5] = e.increment; row[6] = e.step_factor;
    }
    return out;
}

VectorXd u_in(const MechanicsProblem& p, const ArrayD& u, const char* what = "u") {
    if (u.size() != 3 * p.n_nodes())
        throw InputError(std::string(what) + " must have 3 n_nodes = " + std::to_string(3 * p.n_nodes()) +
                         " entries, got " + std::to_string(u.size()));
    return Eigen::Map<const VectorXd>(u.data(), u.size());
}

py::dict checkpoint_out(const SequenceCheckpoint& c) {
    py::dict d;
    d["fingerprint"] = py::int_(c.fingerprint);
    d["next"] = c.next;
    d["time"] = c.time;
    d["load"] = c.load;
    d["u"] = to_numpy(c.u);
    d["activation"] = c.activation.empty() ? py::object(py::none()) : py::object(to_numpy(c.activation));
    d["factor_u"] = c.factor_u.size() ? py::object(to_numpy(c.factor_u)) : py::object(py::none());
    d["factor_load"] = c.factor_load;
    d["factor_alpha"] = c.factor_alpha.empty() ? py::object(py::none()) : py::object(to_numpy(c.factor_alpha));
    d["factor_stale"] = c.factor_stale;
    d["factor_direct"] = c.factor_direct;
    d["factor_rate"] = c.factor_rate;
    d["factor_excess"] = c.factor_excess;
    d["previous_u"] = c.previous_u.size() ? py::object(to_numpy(c.previous_u)) : py::object(py::none());
    d["previous_time"] = c.previous_time;
    d["previous2_u"] = c.previous2_u.size() ? py::object(to_numpy(c.previous2_u)) : py::object(py::none());
    d["previous2_time"] = c.previous2_time;
    return d;
}

SequenceCheckpoint checkpoint_in(const py::dict& d) {
    SequenceCheckpoint c;
    for (const char* k : {"fingerprint", "next", "time", "load", "u", "activation"})
        if (!d.contains(k)) throw InputError(std::string("checkpoint: the entry '") + k + "' is missing");
    c.fingerprint = d["fingerprint"].cast<std::uint64_t>();
    c.next = d["next"].cast<Index>();
    c.time = d["time"].cast<double>();
    c.load = d["load"].cast<double>();
    const auto u = d["u"].cast<ArrayD>();
    c.u = Eigen::Map<const VectorXd>(u.data(), u.size());
    c.activation = optional_vec(d["activation"]);
    if (d.contains("factor_u") && !d["factor_u"].is_none()) {  // optional: older checkpoints have none
        const auto fu = d["factor_u"].cast<ArrayD>();
        c.factor_u = Eigen::Map<const VectorXd>(fu.data(), fu.size());
        c.factor_load = d["factor_load"].cast<double>();
        c.factor_alpha = optional_vec(d["factor_alpha"]);
        c.factor_stale = d["factor_stale"].cast<bool>();
        if (d.contains("factor_direct")) c.factor_direct = d["factor_direct"].cast<bool>();  // older: none
        if (d.contains("factor_rate")) c.factor_rate = d["factor_rate"].cast<double>();        // older: none
        if (d.contains("factor_excess")) c.factor_excess = d["factor_excess"].cast<double>();
    }
    // the predictor's earlier output states (optional: older checkpoints have none, or only the first)
    const auto earlier = [&d](const char* u_key, const char* t_key, VectorXd& u, double& t) {
        if (!d.contains(u_key) || d[u_key].is_none()) return;
        const auto pu = d[u_key].cast<ArrayD>();
        u = Eigen::Map<const VectorXd>(pu.data(), pu.size());
        t = d[t_key].cast<double>();
    };
    earlier("previous_u", "previous_time", c.previous_u, c.previous_time);
    earlier("previous2_u", "previous2_time", c.previous2_u, c.previous2_time);
    return c;
}

/// The activation of a sequence: a (T, n_nodes) array or a callable t -> (n_nodes,).
ActivationFn activation_in(const py::object& a, Index T, Index n_nodes) {
    if (a.is_none()) return [](Index, double) { return std::vector<double>{}; };
    if (PyCallable_Check(a.ptr())) {
        return [a](Index, double t) {
            py::gil_scoped_acquire gil;
            py::object v;
            try {
                v = a(t);
            } catch (py::error_already_set& e) {
                if (e.matches(PyExc_KeyboardInterrupt)) throw Interrupted("activation callable interrupted");
                throw InputError("activation(t) raised at t = " + format_number(t) + " ms: " + std::string(e.what()));
            }
            ArrayD arr;
            try {
                arr = v.cast<ArrayD>();
            } catch (const std::exception&) {
                throw InputError("activation(t) must return numbers (one per node), got " +
                                 detail::python_type_name(v));
            }
            if (arr.ndim() != 1)
                throw InputError("activation(t) must return a 1D array (one value per node), got " +
                                 std::to_string(arr.ndim()) + " dimensions at t = " + format_number(t) + " ms");
            return vec_in<double>(arr);
        };
    }
    const auto arr = a.cast<ArrayD>();
    if (arr.ndim() != 2 || arr.shape(0) != T || arr.shape(1) != n_nodes)
        throw InputError("activation must be a callable of t or an array of shape (output times, n_nodes) = (" +
                         std::to_string(T) + ", " + std::to_string(n_nodes) + ")");
    auto data = std::make_shared<std::vector<double>>(vec_in<double>(arr));
    return [data, n_nodes](Index k, double) {
        return std::vector<double>(data->begin() + k * n_nodes, data->begin() + (k + 1) * n_nodes);
    };
}

py::dict newton_out(const NewtonResult& r, Index n) {
    py::dict d;
    d["converged"] = r.converged;
    d["interrupted"] = r.interrupted;
    d["message"] = r.message;
    d["u"] = to_numpy(r.u);
    d["load"] = r.load;
    d["step_loads"] = to_numpy(r.step_loads);
    d["step_iterations"] = to_numpy(r.step_iterations);
    d["states"] = states_out(r.states, n);
    d["reactions"] = to_numpy(r.reactions);
    d["history"] = history_out(r.history);
    d["cutbacks"] = r.cutbacks;
    d["steps_taken"] = r.steps_taken;
    d["attempts"] = r.attempts;
    d["predictor_factorizations"] = r.predictor_factorizations;
    d["linear_backend"] = r.linear_backend;
    d["assembly_seconds"] = r.assembly_seconds;
    d["factorize_seconds"] = r.factorize_seconds;
    d["solve_seconds"] = r.solve_seconds;
    d["method"] = r.method;
    d["refactorizations"] = r.refactorizations;
    d["krylov_iterations"] = r.krylov_iterations;
    d["projected_cells_max"] = r.projected_cells_max;
    d["fallback_steps"] = r.fallback_steps;
    d["direct_fallbacks"] = r.direct_fallbacks;
    return d;
}

py::dict sequence_out(const SequenceResult& r, Index n) {
    py::dict d;
    d["completed"] = r.completed;
    d["interrupted"] = r.interrupted;
    d["input_error"] = r.input_error;
    d["message"] = r.message;
    d["first"] = r.first;
    d["times"] = to_numpy(r.times);
    d["reactions"] = to_numpy(r.reactions);
    d["reaction_names"] = r.reaction_names;
    d["state_index"] = to_numpy(std::vector<std::int64_t>(r.state_index.begin(), r.state_index.end()));
    d["states"] = states_out(r.states, n);
    d["iterations"] = to_numpy(r.iterations);
    d["cutbacks"] = to_numpy(r.cutbacks);
    d["seconds"] = to_numpy(r.seconds);
    d["assembly_seconds"] = to_numpy(r.assembly_seconds);
    d["factorize_seconds"] = to_numpy(r.factorize_seconds);
    d["solve_seconds"] = to_numpy(r.solve_seconds);
    d["refactorizations"] = to_numpy(std::vector<std::int64_t>(r.refactorizations.begin(), r.refactorizations.end()));
    d["krylov_iterations"] = to_numpy(std::vector<std::int64_t>(r.krylov_iterations.begin(), r.krylov_iterations.end()));
    d["direct_fallbacks"] = to_numpy(std::vector<std::int64_t>(r.direct_fallbacks.begin(), r.direct_fallbacks.end()));
    d["history"] = history_out(r.history);
    d["linear_backend"] = r.linear_backend;
    d["checkpoint"] = checkpoint_out(r.checkpoint);
    return d;
}

std::unique_ptr<MechanicsProblem> make_problem(const py::tuple& gradients, Index n_nodes, const ArrayD& volumes,
                                               const ArrayI& labels, const py::object& fibres,
                                               const py::object& activation, const MaterialAssignment& materials,
                                               const py::object& cell_node, double gradient_drop_tol) {
    ScniModel m;
    m.gradients = drop_small_gradients(csr_in(gradients, n_nodes, 3, "gradients"), gradient_drop_tol);
    m.volumes = vec_in<double>(volumes);
    m.labels = vec_in<std::int64_t>(labels);
    m.fibres = optional_vec(fibres);
    std::vector<std::int64_t> cn;
    if (!cell_node.is_none()) cn = vec_in<std::int64_t>(cell_node.cast<ArrayI>());
    auto p = std::make_unique<MechanicsProblem>(std::move(m), materials, cn);
    p->set_activation(optional_vec(activation));
    return p;
}
}  // namespace

void bind_mechanics(py::module_& m) {
    OptionsBinder<NewtonOptions>(m, "NewtonOptions", "Newton options (mechanics/newton.hpp; SPEC.md §8 defaults).")
        .field("load_steps", &NewtonOptions::load_steps, "load steps of a plain solve")
        .field("max_iterations", &NewtonOptions::max_iterations, "linear solves per step")
        .field("tol_R", &NewtonOptions::tol_R, "|R| <= tol_R F_ref")
        .field("tol_u", &NewtonOptions::tol_u, "|du| <= tol_u max(|u|, spacing)")
        .field("max_cutbacks", &NewtonOptions::max_cutbacks, "step halvings per load step")
        .field("growth_limit", &NewtonOptions::growth_limit, "successive |R| increases that count as divergence")
        .field("spacing", &NewtonOptions::spacing, "s (cm) of the increment test")
        .field("linear_solver", &NewtonOptions::linear_solver, "auto, cholmod, ldlt, umfpack or krylov")
        .nested("solver_options", &NewtonOptions::solver_options, "LinearSolverOptions")
        .field("threads", &NewtonOptions::threads, "OpenMP threads (0: all)")
        .field("store_states", &NewtonOptions::store_states, "keep u of every load step")
        .field("line_search", &NewtonOptions::line_search, "off, safeguard or slope")
        .field("line_search_max", &NewtonOptions::line_search_max, "halvings of eta")
        .field("line_search_slope", &NewtonOptions::line_search_slope, "psi of the slope test")
        .field("method_auto_nodes", &NewtonOptions::method_auto_nodes, "auto: newton_krylov from this many nodes")
        .field("method", &NewtonOptions::method,
               "auto, direct (exact tangent), newton_krylov (GMRES preconditioned by the projected tangent's "
               "factor) or modified (that factor as the Newton matrix)")
        .field("refactor_krylov_iterations", &NewtonOptions::refactor_krylov_iterations,
               "refactor the projected tangent after a GMRES solve needing more iterations")
        .field("refactor_excess", &NewtonOptions::refactor_excess,
               "refactor the projected tangent once its GMRES solves took this multiple of a factorization's "
               "estimated cost (in GMRES iterations) beyond a fresh factor's convergence rate (0: off)")
        .field("direct_krylov_iterations", &NewtonOptions::direct_krylov_iterations,
               "Krylov -> direct rule: GMRES stops after this many iterations (a reused factor is refreshed; with a "
               "fresh one the step and the later ones, until the next refactorization, are exact-tangent direct solves)")
        .field("refactor_contraction", &NewtonOptions::refactor_contraction,
               "modified: refactor when |R| contracts by less than this factor per iteration")
        .field("max_iterations_modified", &NewtonOptions::max_iterations_modified,
               "modified: linear solves per step")
        .field("sequence_refactor_every", &NewtonOptions::sequence_refactor_every,
               "sequences: refactor the projected tangent at output indices k % this == 0 (0: never forced)")
        .field("forcing", &NewtonOptions::forcing,
               "inexact Newton: a Krylov solve stops at forcing x tol_R F_ref / |R| (relative)")
        .field("predictor", &NewtonOptions::predictor,
               "none (each load step starts at the last converged state), secant (extrapolated along the last "
               "converged increment) or tangent (the Euler step -K^-1 dR/ds ds along the path)")
        .field("load_step_control", &NewtonOptions::load_step_control,
               "fixed (whole load steps, halved on failure) or adaptive (sub-step size from the last step's Newton "
               "iterations)")
        .field("step_target_iterations", &NewtonOptions::step_target_iterations,
               "adaptive: Newton iterations per sub-step aimed at");

    m.def(
        "point_loads",
        [](const py::tuple& psi, Index n_nodes, const ArrayD& weights, const ArrayD& values) {
            return to_numpy(point_loads(csr_in(psi, n_nodes, 1, "point-load shape functions"),
                                        vec_in<double>(weights), vec_in<double>(values)));
        },
        py::arg("psi"), py::arg("n_nodes"), py::arg("weights"), py::arg("values"),
        "f_I = sum_q Psi_I(x_q) w_q t_q (3 n_nodes): tractions on faces, body forces on cells.");

    py::class_<MechanicsProblem>(m, "MechanicsProblem",
                                 "The discretization and its terms (mechanics/problem.hpp, SPEC.md §8).")
        .def(py::init(&make_problem), py::arg("gradients"), py::arg("n_nodes"), py::arg("volumes"), py::arg("labels"),
             py::arg("fibres"), py::arg("activation"), py::arg("materials"), py::arg("cell_node") = py::none(),
             py::arg("gradient_drop_tol") = 0.0)
        .def_property_readonly("n_nodes", &MechanicsProblem::n_nodes)
        .def_property_readonly("n_cells", &MechanicsProblem::n_cells)
        .def_property_readonly("tangent_nnz", [](const MechanicsProblem& p) { return p.pattern().nnz(); })
        .def_property_readonly("fingerprint", [](const MechanicsProblem& p) { return py::int_(p.fingerprint()); })
        .def_property_readonly("terms", [](const MechanicsProblem& p) {
            std::vector<std::string> out;
            for (const auto& t : p.terms()) out.push_back(t->describe());
            return out;
        })
        .def_property_readonly("reaction_names", &MechanicsProblem::reaction_names)
        .def_property_readonly("gradients", [](const MechanicsProblem& p) {
            const auto& g = p.model().gradients;
            return py::make_tuple(to_numpy(g.indptr), to_numpy(g.indices), to_numpy(g.values));
        })
        .def("clear_terms", &MechanicsProblem::clear_terms)
        .def(
            "add_penalty",
            [](MechanicsProblem& p, const py::tuple& psi, const ArrayD& points, const ArrayD& areas,
               const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& mask, const ArrayD& g,
               double beta, const std::vector<std::string>& names, const std::vector<std::vector<std::int64_t>>& sets) {
                PenaltyBoundary bc;
                bc.psi = csr_in(psi, p.n_nodes(), 1, "boundary psi");
                bc.points = vec_in<double>(points);
                bc.areas = vec_in<double>(areas);
                bc.mask = vec_in<std::uint8_t>(mask);
                bc.g = vec_in<double>(g);
                bc.beta = beta;
                p.add_term(std::make_shared<PenaltyTerm>(std::move(bc), names, sets));
            },
            py::arg("psi"), py::arg("points"), py::arg("areas"), py::arg("mask"), py::arg("g"), py::arg("beta"),
            py::arg("names"), py::arg("sets"))
        .def(
            "add_dead_load",
            [](MechanicsProblem& p, const ArrayD& f, const std::string& name) {
                p.add_term(std::make_shared<DeadLoadTerm>(Eigen::Map<const VectorXd>(f.data(), f.size()), name));
            },
            py::arg("f"), py::arg("name") = "dead loads")
        .def(
            "add_pressure",
            [](MechanicsProblem& p, const py::tuple& shape, const ArrayD& normals, const ArrayD& weights,
               const ArrayD& pressure) {
                PressureLoad L;
                L.shape = csr_in(shape, p.n_nodes(), 4, "pressure shape functions");
                L.normals = vec_in<double>(normals);
                L.weights = vec_in<double>(weights);
                L.pressure = vec_in<double>(pressure);
                p.add_term(std::make_shared<FollowerPressureTerm>(std::move(L)));
            },
            py::arg("shape"), py::arg("normals"), py::arg("weights"), py::arg("pressure"))
        .def(
            "add_springs",
            [](MechanicsProblem& p, const py::tuple& psi, const ArrayD& points, const ArrayD& stiffness) {
                p.add_term(std::make_shared<SpringTerm>(csr_in(psi, p.n_nodes(), 1, "spring psi"),
                                                        vec_in<double>(points), vec_in<double>(stiffness)));
            },
            py::arg("psi"), py::arg("points"), py::arg("stiffness"))
        .def(
            "set_activation",
            [](MechanicsProblem& p, const py::object& a) { p.set_activation(optional_vec(a)); }, py::arg("activation"),
            "Per-node activation in [0, 1] (None: none); the discretization and pattern are kept.")
        .def_property_readonly("activation",
                               [](const MechanicsProblem& p) {
                                   return p.activation().empty() ? py::object(py::none())
                                                                 : py::object(to_numpy(p.activation()));
                               })
        .def(
            "assemble",
            [](const MechanicsProblem& p, const ArrayD& u, double load, bool tangent, int threads, bool projected) {
                const VectorXd uu = u_in(p, u);
                const std::vector<double> alpha = scaled_activation(p.model(), load);
                SystemState s;
                s.projected = projected;
                {
                    py::gil_scoped_release nogil;
                    p.assemble(uu, LoadPoint{load, alpha.empty() ? nullptr : &alpha}, tangent, s, threads);
                }
                py::dict d;
                d["R"] = to_numpy(s.R);
                d["f_pen"] = to_numpy(s.f_pen);
                d["f_ext"] = to_numpy(s.f_ext);
                d["energy"] = s.energy;
                if (tangent) d["K"] = csc_out(s.K);
                if (tangent && projected) {
                    d["K_spd"] = csc_out(s.K_spd);
                    d["projected_cells"] = s.projected_cells;
                }
                return d;
            },
            py::arg("u"), py::arg("load"), py::arg("tangent") = true, py::arg("threads") = 0,
            py::arg("projected") = false,
            "R, K at (u, load): loads x load, activation x load (a point of the plain solve's ramp); "
            "projected: also K_spd, the tangent with each cell's material tangent clamped to its PSD part.")
        .def(
            "cauchy",
            [](const MechanicsProblem& p, const ArrayD& u, double load, int threads, const py::object& activation) {
                if (activation.is_none())
                    return to_numpy(cell_cauchy_stress(p.model(), p.materials(), u_in(p, u), load, threads));
                std::vector<double> a = p.cell_activation(optional_vec(activation), "activation");
                for (double& x : a) x = load * x;
                return to_numpy(cell_cauchy_stress(p.model(), p.materials(), u_in(p, u), &a, threads));
            },
            py::arg("u"), py::arg("load"), py::arg("threads") = 0, py::arg("activation") = py::none(),
            "Cauchy stress per cell at (u, load); activation (per node) x load, default the problem's field.")
        .def(
            "deformation_gradients",
            [](const MechanicsProblem& p, const ArrayD& u) {
                return to_numpy(smoothed_deformation_gradients(p.model().gradients, u_in(p, u)));
            },
            py::arg("u"))
        .def("check_rigid_body_modes", &MechanicsProblem::check_rigid_body_modes)
        .def(
            "solve",
            [](const MechanicsProblem& p, const NewtonOptions& options, const py::object& progress,
               const py::object& initial) {
                NewtonOptions o = options;
                o.progress = progress_from(progress);
                const VectorXd u0 = initial.is_none() ? VectorXd() : u_in(p, initial.cast<ArrayD>(), "initial");
                NewtonResult r;
                {
                    py::gil_scoped_release nogil;
                    r = solve_newton(p, o, u0);
                }
                return newton_out(r, 3 * p.n_nodes());
            },
            py::arg("options"), py::arg("progress") = py::none(), py::arg("initial") = py::none(),
            "The plain solve: loads and activation ramp from 0 over options.load_steps (newton.hpp).")
        .def(
            "sequence",
            [](const MechanicsProblem& p, const std::vector<double>& times, const py::object& activation,
               const NewtonOptions& options, const py::object& store, const py::object& initial,
               const py::object& initial_activation, double initial_load, const py::object& checkpoint,
               const py::object& progress, Index checkpoint_every, const py::object& on_checkpoint,
               int blas_threads) {
                SequenceOptions so;
                so.blas_threads = blas_threads;
                so.checkpoint_every = checkpoint_every;
                if (!on_checkpoint.is_none()) {
                    if (!PyCallable_Check(on_checkpoint.ptr()))
                        throw InputError("on_checkpoint must be callable (result so far) -> bool or None");
                    const Index n = 3 * p.n_nodes();
                    so.on_checkpoint = [on_checkpoint, n](const SequenceResult& r) {
                        py::gil_scoped_acquire gil;
                        const py::object keep = on_checkpoint(sequence_out(r, n));
                        return keep.is_none() || PyObject_IsTrue(keep.ptr()) == 1;
                    };
                }
                so.times = times;
                so.newton = options;
                so.initial_load = initial_load;
                so.progress = progress_from(progress);
                if (!store.is_none())
                    so.store = vec_in<std::uint8_t>(
                        store.cast<py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>>());
                const ActivationFn fn = activation_in(activation, static_cast<Index>(times.size()), p.n_nodes());
                const VectorXd u0 = initial.is_none() ? VectorXd() : u_in(p, initial.cast<ArrayD>(), "initial");
                const std::vector<double> a0 = optional_vec(initial_activation);
                SequenceCheckpoint ck;
                const bool resume = !checkpoint.is_none();
                if (resume) ck = checkpoint_in(checkpoint.cast<py::dict>());
                SequenceResult r;
                {
                    py::gil_scoped_release nogil;
                    r = solve_sequence(p, fn, so, u0, a0, resume ? &ck : nullptr);
                }
                return sequence_out(r, 3 * p.n_nodes());
            },
            py::arg("times"), py::arg("activation"), py::arg("options"), py::arg("store") = py::none(),
            py::arg("initial") = py::none(), py::arg("initial_activation") = py::none(),
            py::arg("initial_load") = 1.0, py::arg("checkpoint") = py::none(), py::arg("progress") = py::none(),
            py::arg("checkpoint_every") = 0, py::arg("on_checkpoint") = py::none(), py::arg("blas_threads") = 0,
            "Quasi-static sequence (mechanics/sequence.hpp); resumes from a checkpoint dict; in-run checkpoints "
            "on_checkpoint(result dict so far) every checkpoint_every output times.");
}

}  // namespace myoscale::bindings
