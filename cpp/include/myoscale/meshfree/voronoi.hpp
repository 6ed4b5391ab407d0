// Voronoi integration cells for scattered nodes, clipped to the domain
// (SPEC.md §7.3: "Integration cells are Voronoi cells in general").
//
// The unclipped cells come from Qhull (scipy.spatial.Delaunay in Python: the
// Voronoi neighbours of a node are its Delaunay neighbours), passed in as a
// CSR adjacency. The domain is a union of convex pieces, each an intersection
// of half-spaces n . x <= c; a non-convex domain (an L-shape) is given by its
// decomposition into convex pieces that meet face to face (a conforming
// decomposition). Cell L is then
//
//   Omega_L = union_k ( P_k  intersect  prod_{J ~ L} { x : (x - m_LJ) . (x_J - x_L) <= 0 } ),
//
// each term a convex polytope computed by successive half-space clipping
// (polygons in 2D, face-list polyhedra in 3D). Faces lying on a piece plane
// that is interior to the domain (shared by two pieces) cancel within the
// cell and are dropped; every face between two cells L < J is emitted once
// with owner L and neighbour J, so both cells use the same quadrature points
// (conformity). Face quadrature: n_gauss points per edge in 2D; in 3D each
// face polygon is fan-triangulated from its vertex centroid and each triangle
// gets the collapsed (Duffy) n_gauss x n_gauss Gauss rule (exact for linear
// integrands, which is what SCNI-1 needs). Cell volumes are computed from the
// same quadrature (V = (1/dim) \oint x . n), so sum_I b~_I x_I = I holds to
// round-off for every cell.
#pragma once

#include <cstdint>
#include <vector>

#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/scni.hpp"

namespace myoscale::meshfree {

struct VoronoiInput {
    int dim = 3;                             ///< 2 or 3
    std::vector<double> nodes;               ///< n x dim
    std::vector<std::int64_t> nbr_indptr;    ///< n + 1: Voronoi (Delaunay) neighbours of each node
    std::vector<std::int64_t> nbr_indices;
    std::vector<double> plane_normals;       ///< P x dim: domain half-spaces n . x <= c (any length n)
    std::vector<double> plane_offsets;       ///< P
    std::vector<std::int64_t> piece_indptr;  ///< pieces + 1: planes of each convex piece
};

/// Settings of the Voronoi cells (bound as _core.VoronoiOptions).
struct VoronoiOptions {
    int n_gauss = 2;                    ///< Gauss points per edge (2D) / per triangle direction (3D), 1..5
    /// A clipped cell smaller than this fraction of the mean cell volume is
    /// reported as degenerate (node outside the domain, or nearly coincident
    /// nodes); in [0, 1).
    double min_volume_fraction = 1e-6;
    int threads = 1;                    ///< <= 0: all (core/parallel.hpp)
};

/// Range check of the options (InputError naming the field).
void validate(const VoronoiOptions& o);

/// The clipped cells; polls for Ctrl-C between cells (Interrupted).
CellFaces voronoi_cell_faces(const VoronoiInput& in, const VoronoiOptions& options = {});

}  // namespace myoscale::meshfree
