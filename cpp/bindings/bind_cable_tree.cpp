// Bindings for excitation/cable_tree (SPEC.md §1.4, §2.1, §2.2): the tree and
// grid types (read-only arrays), TreeOptions / GrowthOptions, the FHN tree run,
// growth with numpy's PCG64 state, and the PCG64 port (tested against numpy).
// The Python layer (myoscale.excitation.cable_tree) checks types and shapes.
#include "common.hpp"
#include "myoscale/excitation/cable_tree.hpp"
#include "progress_binding.hpp"
#include "struct_binding.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::excitation;

RowMatrixXd to_points(const ArrayD& a, const char* name) {
    const Index n = require_2d(a, name, 3);
    return Eigen::Map<const RowMatrixXd>(a.data(), n, 3);
}

py::array_t<std::int64_t> index_array(const std::vector<Index>& v) {
    return to_numpy(std::vector<std::int64_t>(v.begin(), v.end()));
}

/// numpy PCG64 state (state, inc as Python ints; has_uint32; uinteger) -> Pcg64.
Pcg64 pcg_from(const py::tuple& s) {
    if (s.size() != 4) throw InputError("rng_state must be (state, inc, has_uint32, uinteger)");
    const py::int_ mask(~0ULL);
    const py::object st = s[0], inc = s[1];
    auto lo = [&](const py::object& v) { return v.attr("__and__")(mask).cast<std::uint64_t>(); };
    auto hi = [&](const py::object& v) { return v.attr("__rshift__")(64).cast<std::uint64_t>(); };
    return Pcg64(hi(st), lo(st), hi(inc), lo(inc), s[2].cast<bool>(), s[3].cast<std::uint32_t>());
}

py::tuple pcg_state(const Pcg64& r) {
    const auto s = r.state();
    auto join = [](std::uint64_t h, std::uint64_t l) {
        return py::int_(h).attr("__lshift__")(64).attr("__or__")(py::int_(l));
    };
    return py::make_tuple(join(s[0], s[1]), join(s[2], s[3]), r.has_uint32(), r.uinteger());
}

void bind_options(py::module_& m) {
    OptionsBinder<TreeOptions>(m, "TreeOptions", "Settings of an FHN run on a neural tree (SPEC §1.4, §2.1).")
        .field("dt", &TreeOptions::dt, "time step (SPEC 0.004)")
        .field("t_end", &TreeOptions::t_end, "end time: N = round(t_end/dt) steps")
        .field("junction_area", &TreeOptions::junction_area, "A of the junction equation 8.3 (SPEC 0.1)")
        .field("stimulus_current", &TreeOptions::stimulus_current, "Is at the root (negative excites)")
        .field("stimulus_duration", &TreeOptions::stimulus_duration, "on for the steps n < round(Ts/dt)")
        .field("stimulus_onsets", &TreeOptions::stimulus_onsets,
               "root stimulus train onsets (strictly increasing, in [0, t_end)); empty: one pulse at 0")
        .field("v_initial", &TreeOptions::v_initial, "initial V everywhere")
        .field("w_initial", &TreeOptions::w_initial, "initial W everywhere")
        .field("arrival_level", &TreeOptions::arrival_level, "arrival = first downward crossing of this level")
        .field("interpolate", &TreeOptions::interpolate, "interpolate arrival times linearly in time")
        .field("nmj_threshold", &TreeOptions::nmj_threshold, "NMJ threshold V_th (§2.1)")
        .field("nmj_rearm", &TreeOptions::nmj_rearm, "NMJ re-arm level V_re (§2.1)")
        .field("nmj_refractory", &TreeOptions::nmj_refractory, "NMJ refractory time t_ref (§2.1)")
        .field("probe_nodes", &TreeOptions::probe_nodes, "grid nodes whose V is recorded")
        .field("record_every", &TreeOptions::record_every, "record the probes every k steps")
        .field("allow_unstable", &TreeOptions::allow_unstable, "above a bound: run, stop at divergence")
        .field("bound_v_lo", &TreeOptions::bound_v_lo, "V range of max|f'| in the bounds: lower end")
        .field("bound_v_hi", &TreeOptions::bound_v_hi, "V range of max|f'| in the bounds: upper end");
    OptionsBinder<GrowthOptions>(m, "GrowthOptions", "Settings of the Monte-Carlo tree growth (SPEC §2.2).")
        .field("root", &GrowthOptions::root, "root position r0")
        .field("direction", &GrowthOptions::direction, "initial direction")
        .field("segment_length", &GrowthOptions::segment_length, "segment length l (SPEC 10 dx)")
        .field("theta_max", &GrowthOptions::theta_max, "branching-angle limit (degrees)")
        .field("n_end", &GrowthOptions::n_end, "maximum points served per ending")
        .field("max_retries", &GrowthOptions::max_retries, "distance-test retries")
        .field("max_lloyd", &GrowthOptions::max_lloyd, "2-means iteration cap")
        .field("has_domain", &GrowthOptions::has_domain, "refuse targets outside the domain box")
        .field("domain_lo", &GrowthOptions::domain_lo, "domain box, lower corner")
        .field("domain_hi", &GrowthOptions::domain_hi, "domain box, upper corner");
}

}  // namespace

void bind_cable_tree(py::module_& m) {
    bind_options(m);
    py::class_<NeuralTree>(m, "NeuralTree", "A validated neural tree (SPEC §2.2 step 6); see cable_tree.hpp.")
        .def_property_readonly("points", [](const NeuralTree& t) { return to_numpy(t.points); })
        .def_property_readonly("parent", [](const NeuralTree& t) { return index_array(t.parent); })
        .def_property_readonly("radius", [](const NeuralTree& t) { return to_numpy(t.radius); })
        .def_property_readonly("root", [](const NeuralTree& t) { return t.root; })
        .def_property_readonly("endings", [](const NeuralTree& t) { return index_array(t.endings); })
        .def_property_readonly("served_indptr", [](const NeuralTree& t) { return to_numpy(t.served_indptr); })
        .def_property_readonly("served", [](const NeuralTree& t) { return to_numpy(t.served); })
        .def_property_readonly("path_length", [](const NeuralTree& t) { return to_numpy(t.path_length); })
        .def("__len__", &NeuralTree::size);
    py::class_<TreeGrid>(m, "TreeGrid", "A neural tree resampled at dx for the solver (SPEC §1.4).")
        .def_property_readonly("dx", [](const TreeGrid& g) { return g.dx; })
        .def_property_readonly("n_special", [](const TreeGrid& g) { return g.n_special; })
        .def_property_readonly("positions", [](const TreeGrid& g) { return to_numpy(g.positions); })
        .def_property_readonly("tree_node", [](const TreeGrid& g) { return index_array(g.tree_node); })
        .def_property_readonly("branch_of", [](const TreeGrid& g) { return index_array(g.branch_of); })
        .def_property_readonly("root", [](const TreeGrid& g) { return g.root; })
        .def_property_readonly("endings", [](const TreeGrid& g) { return index_array(g.endings); })
        .def_property_readonly("edges",
                               [](const TreeGrid& g) {
                                   py::array_t<std::int64_t> a({static_cast<py::ssize_t>(g.edges.size() / 2),
                                                                static_cast<py::ssize_t>(2)});
                                   std::copy(g.edges.begin(), g.edges.end(), a.mutable_data());
                                   return a;
                               })
        .def_property_readonly("branches",
                               [](const TreeGrid& g) {
                                   py::dict d;
                                   std::vector<std::int64_t> s, e, n;
                                   std::vector<double> L, h, A;
                                   for (const auto& b : g.branches) {
                                       s.push_back(b.start);
                                       e.push_back(b.end);
                                       n.push_back(b.n_intervals);
                                       L.push_back(b.length);
                                       h.push_back(b.h);
                                       A.push_back(b.area);
                                   }
                                   d["start"] = to_numpy(s);
                                   d["end"] = to_numpy(e);
                                   d["n_intervals"] = to_numpy(n);
                                   d["length"] = to_numpy(L);
                                   d["h"] = to_numpy(h);
                                   d["area"] = to_numpy(A);
                                   return d;
                               })
        .def("__len__", &TreeGrid::size);

    m.def(
        "tree_make",
        [](ArrayD points, ArrayI segments, Index root, ArrayD radius, ArrayI served_indptr, ArrayI served) {
            const RowMatrixXd pts = to_points(points, "points");
            if (segments.ndim() != 2 || segments.shape(1) != 2)
                throw InputError("segments must be an (E, 2) array of node indices");
            std::vector<std::array<Index, 2>> segs(static_cast<size_t>(segments.shape(0)));
            for (size_t e = 0; e < segs.size(); ++e)
                segs[e] = {static_cast<Index>(segments.at(e, 0)), static_cast<Index>(segments.at(e, 1))};
            std::vector<double> r(radius.data(), radius.data() + radius.size());
            std::vector<std::int64_t> ip(served_indptr.data(), served_indptr.data() + served_indptr.size());
            std::vector<std::int64_t> sv(served.data(), served.data() + served.size());
            return make_tree(pts, segs, root, r, ip, sv);
        },
        py::arg("points"), py::arg("segments"), py::arg("root"), py::arg("radius"), py::arg("served_indptr"),
        py::arg("served"), "Build and validate a NeuralTree (SPEC §2.2 step 6).");
    m.def(
        "tree_resample", [](const NeuralTree& t, double dx) { return resample_tree(t, dx); }, py::arg("tree"),
        py::arg("dx"), "Resample a tree at dx for the solver (SPEC §1.4).");
    m.def(
        "tree_stability_bound",
        [](const FhnParameters& p, const TreeGrid& g, double area, double lo, double hi) {
            const TreeBound b = tree_stability_bound(p, g, area, lo, hi);
            py::dict d;
            d["dt"] = b.dt;
            d["junction"] = b.junction;
            d["where"] = b.where;
            d["cable_dt"] = b.cable_dt;
            d["junction_dt"] = b.junction_dt;
            d["junction_node"] = b.junction_node;
            d["cable_branch"] = b.cable_branch;
            return d;
        },
        py::arg("params"), py::arg("grid"), py::arg("junction_area"), py::arg("v_lo"), py::arg("v_hi"),
        "The tightest FTCS bound of the tree (cable per branch, junction per junction).");
    m.def(
        "tree_run_memory_bytes", [](const TreeOptions& o, const TreeGrid& g) { return tree_run_memory_bytes(o, g); },
        py::arg("options"), py::arg("grid"), "Bytes an FHN tree run allocates.");
    m.def(
        "tree_solve_fhn",
        [](const FhnParameters& p, const TreeGrid& g, const TreeOptions& o, py::object progress) {
            const ProgressFn fn = progress_from(progress);
            TreeResult r;
            {
                py::gil_scoped_release nogil;
                r = solve_tree_fhn(p, g, o, fn);
            }
            py::dict d;
            d["n_steps"] = r.n_steps;
            d["stimulus_steps"] = r.stimulus_steps;
            d["n_stimuli"] = r.n_stimuli;
            d["steps_done"] = r.steps_done;
            d["diverged_at_step"] = r.diverged_at_step;
            d["interrupted"] = r.interrupted;
            d["arrival"] = to_numpy(r.arrival);
            d["nmj_ending"] = index_array(r.nmj_ending);
            d["nmj_time"] = to_numpy(r.nmj_time);
            d["probe_t"] = to_numpy(r.probe_t);
            d["probe_v"] = to_numpy(r.probe_v);
            d["v_final"] = to_numpy(r.v_final);
            d["w_final"] = to_numpy(r.w_final);
            return d;
        },
        py::arg("params"), py::arg("grid"), py::arg("options"), py::arg("progress") = py::none(),
        "FHN on a neural tree by FTCS with the junction balance (SPEC §1.4, §2.1).");
    m.def(
        "tree_fhn_advance",
        [](const FhnParameters& p, const TreeGrid& g, double dt, double area, py::array_t<double> v,
           py::array_t<double> w, Index n_steps) {
            if (v.ndim() != 1 || w.ndim() != 1 || v.shape(0) != g.size() || w.shape(0) != g.size() ||
                !(v.flags() & py::array::c_style) || !(w.flags() & py::array::c_style))
                throw InputError("v and w must be C-contiguous float64 arrays with one entry per grid node (" +
                                 std::to_string(g.size()) + ")");
            double* vp = v.mutable_data();
            double* wp = w.mutable_data();
            Index done;
            {
                py::gil_scoped_release nogil;
                done = tree_fhn_advance(p, g, dt, area, vp, wp, n_steps);
            }
            return done;
        },
        py::arg("params"), py::arg("grid"), py::arg("dt"), py::arg("junction_area"), py::arg("v"), py::arg("w"),
        py::arg("n_steps"), "Benchmark kernel: n_steps unstimulated tree FTCS steps in place.");
    m.def(
        "tree_grow",
        [](ArrayD targets, const GrowthOptions& o, py::tuple rng_state) {
            const RowMatrixXd P = to_points(targets, "targets");
            Pcg64 rng = pcg_from(rng_state);
            GrowthStats st;
            NeuralTree t;
            {
                py::gil_scoped_release nogil;
                t = grow_tree(P, o, rng, &st);
            }
            py::dict s;
            s["rejected"] = st.rejected;
            s["straight"] = st.straight;
            s["median_splits"] = st.median_splits;
            s["lloyd_iterations"] = st.lloyd_iterations;
            return py::make_tuple(t, s, pcg_state(rng));
        },
        py::arg("targets"), py::arg("options"), py::arg("rng_state"),
        "Monte-Carlo tree growth (SPEC §2.2) from numpy PCG64 state; returns (tree, stats, rng_state).");
    m.def(
        "tree_segment_distance",
        [](std::array<double, 3> a, std::array<double, 3> b, std::array<double, 3> c, std::array<double, 3> d) {
            return segment_distance(a.data(), b.data(), c.data(), d.data());
        },
        py::arg("a"), py::arg("b"), py::arg("c"), py::arg("d"), "Minimum distance between segments [a,b], [c,d].");

    py::class_<Pcg64>(m, "Pcg64", "numpy's PCG64 stream and Generator conversions, bit for bit (SPEC §2.2).")
        .def(py::init([](py::tuple s) { return pcg_from(s); }), py::arg("rng_state"))
        .def("next64", &Pcg64::next64)
        .def("next32", &Pcg64::next32)
        .def("next_double", &Pcg64::next_double)
        .def("uniform", &Pcg64::uniform, py::arg("low"), py::arg("high"))
        .def("bounded", &Pcg64::bounded, py::arg("range"))
        .def("choice2", [](Pcg64& r, std::int64_t n) {
            const auto c = r.choice2(n);
            return py::make_tuple(c[0], c[1]);
        }, py::arg("n"))
        .def("state", [](const Pcg64& r) { return pcg_state(r); });
}

}  // namespace myoscale::bindings
