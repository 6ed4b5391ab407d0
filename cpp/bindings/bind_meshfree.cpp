// Bindings for meshfree/: B-spline kernels, RK shape functions (SPEC.md §7.1-7.2)
// and SCNI cells and smoothed gradients (§7.3). Sparse results cross as CSR
// triplets (indptr, indices, values with `width` columns); the Python layer
// (myoscale.meshfree) wraps them in scipy.sparse.csr_matrix.
#include "common.hpp"
#include "struct_binding.hpp"
#include "myoscale/core/validate.hpp"
#include "myoscale/meshfree/kernel.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"
#include "myoscale/meshfree/voronoi.hpp"
#include "myoscale/meshfree/voxel.hpp"

namespace myoscale::bindings {

namespace {

using namespace myoscale::meshfree;

KernelKind parse_kernel(const std::string& s) {
    if (s == "cubic") return KernelKind::CubicBSpline;
    if (s == "quintic") return KernelKind::QuinticBSpline;
    throw InputError("kernel must be 'cubic' or 'quintic', got '" + s + "'");
}

/// Hand a vector's buffer to NumPy without copying (the array owns it).
template <class T, class A>
py::array_t<T> move_to_numpy(std::vector<T, A>&& v, std::vector<py::ssize_t> shape) {
    auto* owner = new std::vector<T, A>(std::move(v));
    py::capsule free_when_done(owner, [](void* p) { delete static_cast<std::vector<T, A>*>(p); });
    return py::array_t<T>(shape, owner->data(), free_when_done);
}

py::tuple csr_to_python(CsrRows&& c) {
    const auto nnz = static_cast<py::ssize_t>(c.nnz()), rows = static_cast<py::ssize_t>(c.indptr.size());
    const auto width = static_cast<py::ssize_t>(c.width);
    auto indptr = move_to_numpy(std::move(c.indptr), {rows});
    auto indices = move_to_numpy(std::move(c.indices), {nnz});
    auto values = move_to_numpy(std::move(c.values), {nnz, width});
    return py::make_tuple(indptr, indices, values);
}

/// (indptr, indices, [plane, ...]): the final-form CSR, handed over without copying.
py::tuple planes_to_python(CsrPlanes&& c) {
    const auto nnz = static_cast<py::ssize_t>(c.nnz()), rows = static_cast<py::ssize_t>(c.indptr.size());
    py::list planes;
    for (auto& p : c.planes) planes.append(move_to_numpy(std::move(p), {nnz}));
    return py::make_tuple(move_to_numpy(std::move(c.indptr), {rows}), move_to_numpy(std::move(c.indices), {nnz}),
                          planes);
}

CellFaces faces_from_python(int dim, ArrayD points, ArrayD normals, ArrayD weights, ArrayI owner, ArrayI neighbour,
                            ArrayD volumes) {
    const Index q = require_2d(points, "face points", dim);
    if (require_2d(normals, "face normals", dim) != q || require_1d(weights, "face weights") != q ||
        owner.ndim() != 1 || owner.shape(0) != q || neighbour.ndim() != 1 || neighbour.shape(0) != q)
        throw InputError("face points, normals, weights, owner and neighbour must have one row per face point (" +
                         std::to_string(q) + ")");
    CellFaces f;
    f.dim = dim;
    f.n_cells = require_1d(volumes, "cell volumes");
    f.points.assign(points.data(), points.data() + q * dim);
    f.normals.assign(normals.data(), normals.data() + q * dim);
    f.weights.assign(weights.data(), weights.data() + q);
    f.owner.assign(owner.data(), owner.data() + q);
    f.neighbour.assign(neighbour.data(), neighbour.data() + q);
    f.volumes.assign(volumes.data(), volumes.data() + f.n_cells);
    return f;
}

py::dict faces_to_python(const CellFaces& f) {
    py::dict d;
    const auto q = static_cast<py::ssize_t>(f.weights.size());
    py::array_t<double> pts({q, static_cast<py::ssize_t>(f.dim)}), nrm({q, static_cast<py::ssize_t>(f.dim)});
    std::copy(f.points.begin(), f.points.end(), pts.mutable_data());
    std::copy(f.normals.begin(), f.normals.end(), nrm.mutable_data());
    d["points"] = pts;
    d["normals"] = nrm;
    d["weights"] = to_numpy(f.weights);
    d["owner"] = to_numpy(f.owner);
    d["neighbour"] = to_numpy(f.neighbour);
    d["volumes"] = to_numpy(f.volumes);
    return d;
}

using ArrayU8 = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;

/// A voxel mask (dim-dimensional uint8 array, C order) with its spacing and origin.
VoxelMask voxel_mask_from_python(const ArrayU8& mask, const std::vector<double>& spacing,
                                 const std::vector<double>& origin) {
    VoxelMask m;
    m.grid.dim = static_cast<int>(mask.ndim());
    if (m.grid.dim < 1 || m.grid.dim > 3 || spacing.size() != static_cast<std::size_t>(m.grid.dim) ||
        origin.size() != spacing.size())
        throw InputError("the voxel mask must be 1, 2 or 3-dimensional with one spacing and origin entry per "
                         "direction, got a " + std::to_string(mask.ndim()) + "D mask, " +
                         std::to_string(spacing.size()) + " spacings and " + std::to_string(origin.size()) +
                         " origin entries");
    for (int i = 0; i < m.grid.dim; ++i) {
        m.grid.shape[i] = static_cast<Index>(mask.shape(i));
        m.grid.spacing[i] = spacing[i];
        m.grid.origin[i] = origin[i];
    }
    m.mask.assign(mask.data(), mask.data() + mask.size());
    return m;
}

/// (indptr, indices, [values of each component], n_patterns), all without copies.
py::tuple pattern_rows_to_python(PatternRows&& r) {
    const py::tuple csr = planes_to_python(std::move(r.csr));
    return py::make_tuple(csr[0], csr[1], csr[2], r.n_patterns);
}

}  // namespace

void bind_meshfree(py::module_& m) {
    OptionsBinder<RKParameters>(m, "RKParameters",
                                "Reproducing-kernel settings (SPEC.md §7.1-7.2). Support sizes (the dilation) "
                                "belong to the NodeSet: grid_nodes(..., dilation=), scattered_nodes(..., dilation=).")
        .choice("kernel", &RKParameters::kernel,
                {{"cubic", KernelKind::CubicBSpline}, {"quintic", KernelKind::QuinticBSpline}},
                "B-spline kernel: 'cubic' (eq 5.11, default) or 'quintic' (eq 5.12)")
        .choice("support", &RKParameters::support, {{"box", SupportShape::Box}, {"radial", SupportShape::Radial}},
                "'box' (tensor product, default for pixel grids) or 'radial'")
        .choice("basis", &RKParameters::basis, {{"linear", BasisOrder::Linear}, {"quadratic", BasisOrder::Quadratic}},
                "'linear' (default) or 'quadratic' (needs d >= 2 on grids)")
        .field("rcond_min", &RKParameters::rcond_min,
               "smallest accepted reciprocal condition number of the scaled moment matrix, in [0, 1); "
               "below it evaluation raises InputError")
        .cls()
        .def("validate", [](const RKParameters& p) { validate(p); }, "Range-check the fields (InputError).");

    OptionsBinder<VoronoiOptions>(m, "VoronoiOptions", "Settings of the clipped Voronoi cells (SPEC.md §7.3).")
        .field("n_gauss", &VoronoiOptions::n_gauss, "Gauss points per edge (2D) / triangle direction (3D), 1..5")
        .field("min_volume_fraction", &VoronoiOptions::min_volume_fraction,
               "cells below this fraction of the mean volume are degenerate, in [0, 1)")
        .field("threads", &VoronoiOptions::threads, "threads (<= 0: all)");

    m.def(
        "meshfree_kernel",
        [](ArrayD z, const std::string& kind) {
            const KernelKind k = parse_kernel(kind);
            py::array_t<double> phi(z.request().shape), dphi(z.request().shape);
            const double* zp = z.data();
            double* p = phi.mutable_data();
            double* d = dphi.mutable_data();
            for (py::ssize_t i = 0; i < z.size(); ++i) {
                if (!(zp[i] >= 0.0)) throw InputError("kernel argument z must be >= 0 and finite, got " + format_number(zp[i]));
                const KernelValue v = bspline(k, zp[i]);
                p[i] = v.phi;
                d[i] = v.dphi;
            }
            return py::make_tuple(phi, dphi);
        },
        py::arg("z"), py::arg("kind"), "B-spline kernel phi(z) and dphi/dz (SPEC.md §7.1).");

    py::class_<ReproducingKernel>(m, "ReproducingKernel",
                                  "RK shape functions over fixed nodes and supports (SPEC.md §7.2).")
        .def(py::init([](ArrayD nodes, ArrayD support, const RKParameters& parameters) {
                 const Index n = require_2d(nodes, "nodes");
                 const int dim = static_cast<int>(nodes.shape(1));
                 if (require_2d(support, "support", dim) != n)
                     throw InputError("support must have one row per node (" + std::to_string(n) + ")");
                 return ReproducingKernel(nodes.data(), support.data(), n, dim, parameters);
             }),
             py::arg("nodes"), py::arg("support"), py::arg("parameters"))
        .def_property_readonly("dim", &ReproducingKernel::dim)
        .def_property_readonly("n_nodes", &ReproducingKernel::n_nodes)
        .def(
            "evaluate",
            [](const ReproducingKernel& rk, ArrayD points, bool gradients, int threads) {
                const Index n = require_2d(points, "points", rk.dim());
                CsrPlanes c;
                {
                    py::gil_scoped_release nogil;
                    c = rk.evaluate_planes(points.data(), n, gradients, threads);
                }
                return planes_to_python(std::move(c));
            },
            py::arg("points"), py::arg("gradients"), py::arg("threads") = 1,
            "CSR (indptr int64, indices int32, [Psi] or [Psi, dPsi/dx_1, ...] arrays of nnz values) at the points.")
        .def(
            "smoothed_gradients",
            [](const ReproducingKernel& rk, ArrayD points, ArrayD normals, ArrayD weights, ArrayI owner,
               ArrayI neighbour, ArrayD volumes, int threads) {
                const CellFaces f = faces_from_python(rk.dim(), points, normals, weights, owner, neighbour, volumes);
                CsrRows c;
                {
                    py::gil_scoped_release nogil;
                    c = smoothed_gradients(rk, f, threads);
                }
                return csr_to_python(std::move(c));
            },
            py::arg("points"), py::arg("normals"), py::arg("weights"), py::arg("owner"), py::arg("neighbour"),
            py::arg("volumes"), py::arg("threads") = 1,
            "SCNI smoothed gradients (SPEC.md §7.3): CSR (n_cells x n_nodes) with dim values per entry.")
        .def(
            "voxel_smoothed_gradients",
            [](const ReproducingKernel& rk, ArrayU8 mask, std::vector<double> spacing, std::vector<double> origin,
               int n_gauss, int threads) {
                const VoxelMask vm = voxel_mask_from_python(mask, spacing, origin);
                PatternRows r;
                {
                    py::gil_scoped_release nogil;
                    r = voxel_smoothed_gradients(rk, vm, n_gauss, threads);
                }
                return pattern_rows_to_python(std::move(r));
            },
            py::arg("mask"), py::arg("spacing"), py::arg("origin"), py::arg("n_gauss"), py::arg("threads") = 1,
            "SCNI smoothed gradients of the masked box cells, one computation per neighbourhood pattern: "
            "(indptr, indices, [dim arrays of nnz values], n_patterns).")
        .def(
            "voxel_node_shape_functions",
            [](const ReproducingKernel& rk, ArrayU8 mask, std::vector<double> spacing, std::vector<double> origin,
               int threads) {
                const VoxelMask vm = voxel_mask_from_python(mask, spacing, origin);
                PatternRows r;
                {
                    py::gil_scoped_release nogil;
                    r = voxel_node_shape_functions(rk, vm, threads);
                }
                return pattern_rows_to_python(std::move(r));
            },
            py::arg("mask"), py::arg("spacing"), py::arg("origin"), py::arg("threads") = 1,
            "Psi and grad Psi at the mask's nodes, one computation per neighbourhood pattern: "
            "(indptr, indices, [1 + dim arrays of nnz values], n_patterns).");

    m.def(
        "meshfree_masked_box_cell_faces",
        [](ArrayU8 mask, std::vector<double> spacing, std::vector<double> origin, int n_gauss) {
            const VoxelMask vm = voxel_mask_from_python(mask, spacing, origin);
            CellFaces f;
            {
                py::gil_scoped_release nogil;
                f = masked_box_cell_faces(vm, n_gauss);
            }
            return faces_to_python(f);
        },
        py::arg("mask"), py::arg("spacing"), py::arg("origin"), py::arg("n_gauss"),
        "Face quadrature of the SCNI box cells of the mask's voxels (boundary faces toward non-node voxels; "
        "clipped to the image's box of voxel centres), SPEC.md §7.3, §9.1.");

    m.def(
        "meshfree_box_cell_faces",
        [](std::vector<Index> shape, std::vector<double> spacing, std::vector<double> origin, int n_gauss) {
            BoxGrid g;
            g.dim = static_cast<int>(shape.size());
            if (g.dim < 1 || g.dim > 3 || spacing.size() != shape.size() || origin.size() != shape.size())
                throw InputError("shape, spacing and origin must have the same length 1, 2 or 3");
            for (int i = 0; i < g.dim; ++i) {
                g.shape[i] = shape[i];
                g.spacing[i] = spacing[i];
                g.origin[i] = origin[i];
            }
            CellFaces f;
            {
                py::gil_scoped_release nogil;
                f = box_cell_faces(g, n_gauss);
            }
            return faces_to_python(f);
        },
        py::arg("shape"), py::arg("spacing"), py::arg("origin"), py::arg("n_gauss"),
        "Face quadrature of the box integration cells of a node grid, clipped to its bounding box (SPEC.md §7.3).");

    m.def(
        "meshfree_voronoi_cell_faces",
        [](ArrayD nodes, ArrayI nbr_indptr, ArrayI nbr_indices, ArrayD plane_normals, ArrayD plane_offsets,
           ArrayI piece_indptr, const VoronoiOptions& options) {
            const Index n = require_2d(nodes, "nodes");
            const int dim = static_cast<int>(nodes.shape(1));
            VoronoiInput in;
            in.dim = dim;
            in.nodes.assign(nodes.data(), nodes.data() + n * dim);
            in.nbr_indptr.assign(nbr_indptr.data(), nbr_indptr.data() + nbr_indptr.size());
            in.nbr_indices.assign(nbr_indices.data(), nbr_indices.data() + nbr_indices.size());
            const Index np = require_2d(plane_normals, "plane normals", dim);
            if (require_1d(plane_offsets, "plane offsets") != np)
                throw InputError("plane offsets must have one entry per plane normal");
            in.plane_normals.assign(plane_normals.data(), plane_normals.data() + np * dim);
            in.plane_offsets.assign(plane_offsets.data(), plane_offsets.data() + np);
            in.piece_indptr.assign(piece_indptr.data(), piece_indptr.data() + piece_indptr.size());
            CellFaces f;
            {
                py::gil_scoped_release nogil;
                f = voronoi_cell_faces(in, options);
            }
            return faces_to_python(f);
        },
        py::arg("nodes"), py::arg("nbr_indptr"), py::arg("nbr_indices"), py::arg("plane_normals"),
        py::arg("plane_offsets"), py::arg("piece_indptr"), py::arg("options"),
        "Face quadrature of Voronoi cells clipped to a union of convex pieces (SPEC.md §7.3).");
}

}  // namespace myoscale::bindings
