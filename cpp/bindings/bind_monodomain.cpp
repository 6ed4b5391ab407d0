// Bindings for excitation/monodomain (SPEC.md §1.5): the conductivity table
// MonodomainParameters, the option structs (MonodomainAssemblyOptions,
// MonodomainOptions, StimulusZone), the assembled system as an opaque object,
// zone loads / probe matrices as opaque Csr32, and the run. The Python layer
// (myoscale.excitation.monodomain) checks types and shapes. Long calls release the GIL.
#include "common.hpp"
#include "myoscale/excitation/monodomain.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::excitation;

py::tuple csr32_tuple(const Csr32& c) {
    return py::make_tuple(to_numpy(c.indptr), to_numpy(c.indices), to_numpy(c.values),
                          py::make_tuple(c.n_rows, c.n_cols));
}

void bind_options(py::module_& m) {
    OptionsBinder<MonodomainAssemblyOptions>(m, "MonodomainAssemblyOptions",
                                             "Quadrature, mass and fibre settings of the RK-Galerkin FHN (SPEC §1.5).")
        .field("gauss", &MonodomainAssemblyOptions::gauss, "Gauss points per direction per cell (§8.5: 3)")
        .choice("mass", &MonodomainAssemblyOptions::mass, {{"lumped", MassKind::Lumped}, {"consistent", MassKind::Consistent}},
                "row-sum lumped (default) or consistent mass")
        .choice("fibres_at", &MonodomainAssemblyOptions::fibres_at,
                {{"nodes", FibreLocation::Nodes}, {"quadrature", FibreLocation::Quadrature}},
                "fibres given per node (interpolated, renormalised) or per quadrature point")
        .field("unit_tolerance", &MonodomainAssemblyOptions::unit_tolerance, "| |e| - 1 | accepted for a fibre vector")
        .field("threads", &MonodomainAssemblyOptions::threads, "0: all cores");
    OptionsBinder<StimulusZone>(m, "StimulusZone", "A stimulation zone: a box [lo, hi] or a ball (SPEC §1.5).")
        .choice("shape", &StimulusZone::shape, {{"box", ZoneShape::Box}, {"ball", ZoneShape::Ball}}, "box or ball")
        .field("lo", &StimulusZone::lo, "box: lower corner")
        .field("hi", &StimulusZone::hi, "box: upper corner")
        .field("center", &StimulusZone::center, "ball: centre")
        .field("radius", &StimulusZone::radius, "ball: radius r_s");
    OptionsBinder<MonodomainOptions>(m, "MonodomainOptions", "Settings of a 3D FHN run (SPEC §1.5).")
        .choice("scheme", &MonodomainOptions::scheme,
                {{"euler", MonodomainScheme::ForwardEuler}, {"imex", MonodomainScheme::Imex}}, "time stepping")
        .field("dt", &MonodomainOptions::dt, "time step; 0: min(dt_max, 0.9 dt_c)")
        .field("dt_max", &MonodomainOptions::dt_max, "cap of the automatic step (§1.5: 0.003 ms)")
        .field("t_end", &MonodomainOptions::t_end, "end time: N = round(t_end/dt) steps")
        .field("stimulus_current", &MonodomainOptions::stimulus_current, "Is in an active zone (negative excites)")
        .field("stimulus_duration", &MonodomainOptions::stimulus_duration, "Ts of every event")
        .field("event_times", &MonodomainOptions::event_times, "event times (non-decreasing); empty: all zones at 0")
        .field("event_zones", &MonodomainOptions::event_zones, "zone of each event")
        .field("level", &MonodomainOptions::level, "arrival = downward crossing of this level")
        .field("interpolate", &MonodomainOptions::interpolate, "interpolate arrival times in time")
        .field("bound_v_lo", &MonodomainOptions::bound_v_lo, "V range of max|f'|: lower end")
        .field("bound_v_hi", &MonodomainOptions::bound_v_hi, "V range of max|f'|: upper end")
        .field("power_iterations", &MonodomainOptions::power_iterations, "power iterations at most")
        .field("power_tol", &MonodomainOptions::power_tol, "relative change that stops the power iteration")
        .field("cg_tol", &MonodomainOptions::cg_tol, "relative residual of the CG solves")
        .field("cg_max_iterations", &MonodomainOptions::cg_max_iterations, "SolverError beyond")
        .field("snapshot_times", &MonodomainOptions::snapshot_times, "record V^h at the nodes at these times")
        .field("threads", &MonodomainOptions::threads, "0: all cores");
}

py::dict stability_dict(const StabilityInfo& s) {
    py::dict d;
    d["lambda_max"] = s.lambda_max;
    d["iterations"] = s.iterations;
    d["max_abs_fprime"] = s.max_abs_fprime;
    d["dt_bound"] = s.dt_bound;
    d["dt"] = s.dt;
    return d;
}

}  // namespace

void bind_monodomain(py::module_& m) {
    bind_parameters(m, "MonodomainParameters", monodomain_parameter_table());
    bind_options(m);
    py::class_<Csr32>(m, "Csr32", "CSR matrix with 32-bit column indices (zone loads, probe shape functions).")
        .def_property_readonly("shape", [](const Csr32& c) { return py::make_tuple(c.n_rows, c.n_cols); })
        .def("to_tuple", &csr32_tuple, "(indptr, indices, values, shape)");
    py::class_<MonodomainSystem>(m, "MonodomainSystem", "Assembled RK-Galerkin FHN operators (SPEC §1.5).")
        .def_readonly("dim", &MonodomainSystem::dim)
        .def_readonly("n_nodes", &MonodomainSystem::n_nodes)
        .def_readonly("n_cells", &MonodomainSystem::n_cells)
        .def_readonly("n_quadrature", &MonodomainSystem::n_quadrature)
        .def_readonly("consistent", &MonodomainSystem::consistent)
        .def("memory_bytes", &MonodomainSystem::memory_bytes)
        .def("step_bytes", &MonodomainSystem::step_bytes,
             "bytes a lumped forward-Euler step touches (the bandwidth bound's count)")
        .def_property_readonly("psi_entries", [](const MonodomainSystem& s) { return s.block_values.size(); },
                               "stored entries of the shared Ψ blocks")
        .def_property_readonly("n_blocks", &MonodomainSystem::n_blocks, "distinct Ψ blocks shared by the cells")
        .def_property_readonly("lumped_mass", [](const MonodomainSystem& s) { return to_numpy(s.lumped_mass); })
        .def_property_readonly("quadrature_points", [](const MonodomainSystem& s) {
            py::array_t<double> a({static_cast<py::ssize_t>(s.n_quadrature), static_cast<py::ssize_t>(s.dim)});
            std::copy(s.quad_points.begin(), s.quad_points.end(), a.mutable_data());
            return a;
        })
        .def_property_readonly("quadrature_weights", [](const MonodomainSystem& s) { return to_numpy(s.quad_weights); })
        .def("stiffness", [](const MonodomainSystem& s) { return csr32_tuple(s.stiffness); }, "K (without c1)")
        .def("mass", [](const MonodomainSystem& s) {
            Csr32 c = s.stiffness;
            c.values = s.mass_values;
            if (c.values.empty()) throw InputError("the consistent mass was not assembled (mass='lumped')");
            return csr32_tuple(c);
        }, "consistent M on K's pattern")
        .def("psi_nodes", [](const MonodomainSystem& s) { return csr32_tuple(s.psi_nodes); }, "Ψ_J(x_I)");

    m.def("monodomain_triad", [](std::array<double, 3> e1) {
        std::array<double, 3> e2{}, e3{};
        fibre_triad(e1.data(), e2.data(), e3.data());
        return py::make_tuple(e2, e3);
    }, py::arg("e1"), "e2, e3 completing the unit fibre e1 (§1.5).");
    m.def("monodomain_conductivity", [](const MonodomainParameters& p, ArrayD e1) {
        const Index dim = require_1d(e1, "e1");
        if (dim < 1 || dim > 3) throw InputError("e1 must have 1, 2 or 3 entries");
        py::array_t<double> d({static_cast<py::ssize_t>(dim), static_cast<py::ssize_t>(dim)});
        rotated_conductivity(p, static_cast<int>(dim), e1.data(), d.mutable_data());
        return d;
    }, py::arg("params"), py::arg("e1"), "D = R D_loc R^T (§1.5).");
    m.def("monodomain_gauss_legendre", [](int n) {
        std::vector<double> x, w;
        gauss_legendre(n, x, w);
        return py::make_tuple(to_numpy(x), to_numpy(w));
    }, py::arg("n"));
    m.def(
        "monodomain_assemble",
        [](const meshfree::ReproducingKernel& rk, ArrayD cell_lo, ArrayD cell_hi, py::object fibres,
           const MonodomainParameters& D, const MonodomainAssemblyOptions& o) {
            const Index nc = require_2d(cell_lo, "cell_lo", rk.dim());
            if (require_2d(cell_hi, "cell_hi", rk.dim()) != nc) throw InputError("cell_hi must have as many rows as cell_lo");
            ArrayD f;
            Index nf = 0;
            if (!fibres.is_none()) {
                f = fibres.cast<ArrayD>();
                nf = require_2d(f, "fibres", rk.dim());
            }
            const double* fp = fibres.is_none() ? nullptr : f.data();
            py::gil_scoped_release nogil;
            return assemble_monodomain(rk, cell_lo.data(), cell_hi.data(), nc, fp, nf, D, o);
        },
        py::arg("rk"), py::arg("cell_lo"), py::arg("cell_hi"), py::arg("fibres"), py::arg("conductivity"),
        py::arg("options"), "Assemble M, K, Ψ blocks over box cells (SPEC §1.5).");
    m.def(
        "monodomain_zone_loads",
        [](const meshfree::ReproducingKernel& rk, const MonodomainSystem& s, ArrayD cell_lo, ArrayD cell_hi,
           const std::vector<StimulusZone>& zones, int zone_gauss, int threads) {
            if (require_2d(cell_lo, "cell_lo", s.dim) != s.n_cells || require_2d(cell_hi, "cell_hi", s.dim) != s.n_cells)
                throw InputError("cell_lo / cell_hi must be the cells of the assembly");
            py::gil_scoped_release nogil;
            return zone_loads(rk, s, cell_lo.data(), cell_hi.data(), zones, zone_gauss, threads);
        },
        py::arg("rk"), py::arg("system"), py::arg("cell_lo"), py::arg("cell_hi"), py::arg("zones"),
        py::arg("zone_gauss"), py::arg("threads"), "b_z,I = ∫_zone Ψ_I (zones x nodes).");
    m.def("monodomain_zone_node_counts", &zone_node_counts, py::arg("system"), py::arg("zones"));
    m.def(
        "monodomain_probe_matrix",
        [](const meshfree::ReproducingKernel& rk, ArrayD points, int threads) {
            const Index n = require_2d(points, "probes", rk.dim());
            py::gil_scoped_release nogil;
            return to_csr32(rk.evaluate(points.data(), n, false, threads));
        },
        py::arg("rk"), py::arg("points"), py::arg("threads"), "Ψ at probe points.");
    m.def(
        "monodomain_stability",
        [](const MonodomainSystem& s, const FhnParameters& p, const MonodomainOptions& o) {
            StabilityInfo st;
            {
                py::gil_scoped_release nogil;
                st = monodomain_stability(s, p, o);
            }
            return stability_dict(st);
        },
        py::arg("system"), py::arg("params"), py::arg("options"), "λ_max by power iteration and the step bound.");
    m.def(
        "monodomain_run",
        [](const MonodomainSystem& s, const FhnParameters& p, const Csr32& loads, py::object probes,
           const MonodomainOptions& o, py::object progress) {
            const Csr32 none;
            const Csr32& pr = probes.is_none() ? none : probes.cast<const Csr32&>();
            const ProgressFn fn = progress_from(progress);
            MonodomainResult r;
            {
                py::gil_scoped_release nogil;
                r = run_monodomain(s, p, loads, pr, o, fn);
            }
            py::dict d;
            d["stability"] = stability_dict(r.stability);
            d["n_steps"] = r.n_steps;
            d["steps_done"] = r.steps_done;
            d["interrupted"] = r.interrupted;
            d["cg_iterations"] = r.cg_iterations;
            d["arrival"] = to_numpy(r.arrival);
            d["crossings"] = to_numpy(std::vector<std::int64_t>(r.crossings.begin(), r.crossings.end()));
            d["probe_v"] = to_numpy(r.probe_v);
            d["snapshot_steps"] = to_numpy(std::vector<std::int64_t>(r.snapshot_steps.begin(), r.snapshot_steps.end()));
            d["snapshots_v"] = to_numpy(r.snapshots_v);
            d["d_final"] = to_numpy(r.d_final);
            d["v_final"] = to_numpy(r.v_final);
            d["w_final"] = to_numpy(r.w_final);
            return d;
        },
        py::arg("system"), py::arg("params"), py::arg("loads"), py::arg("probes"), py::arg("options"),
        py::arg("progress") = py::none(), "Run the RK-Galerkin FHN (SPEC §1.5).");
    m.def(
        "monodomain_euler_steps",
        [](const MonodomainSystem& s, const FhnParameters& p, double dt, Index n_steps, ArrayD d0, ArrayD w0, int threads) {
            VectorXd d = Eigen::Map<const VectorXd>(d0.data(), require_1d(d0, "d"));
            VectorXd w = Eigen::Map<const VectorXd>(w0.data(), require_1d(w0, "w"));
            std::vector<double> scratch;
            {
                py::gil_scoped_release nogil;
                monodomain_euler_steps(s, p, dt, n_steps, d, w, scratch, threads);
            }
            return py::make_tuple(to_numpy(d), to_numpy(w));
        },
        py::arg("system"), py::arg("params"), py::arg("dt"), py::arg("n_steps"), py::arg("d"), py::arg("w"),
        py::arg("threads"), "n_steps lumped forward-Euler steps without stimulus (benchmark kernel).");
}

}  // namespace myoscale::bindings
