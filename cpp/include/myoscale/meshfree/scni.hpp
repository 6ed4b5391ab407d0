// Stabilized conforming nodal integration (SCNI, SPEC.md §7.3, dissertation
// eqs 5.13-5.15): smoothed gradients by boundary integration over nodal
// integration cells,
//
//   b~_iI(x_L) = (1/V_L) \oint_{dOmega_L} Psi_I(x) n_i(x) dGamma.
//
// The cells are described only by their face quadrature (CellFaces): each
// face point belongs to an owner cell (outward normal n) and, for interior
// faces, to a neighbour cell (which sees -n). Every interior face point is
// therefore shared by the two cells it separates, which is what makes the
// cells conform: sum_L V_L b~_I(x_L) telescopes to the domain-boundary
// integral (SCNI-1). Box cells of node grids are built here; Voronoi cells in
// voronoi.hpp; any other tessellation can be passed in from Python.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

namespace myoscale::meshfree {

struct CellFaces {
    int dim = 3;
    Index n_cells = 0;
    std::vector<double> points;              ///< Q x dim face quadrature points
    std::vector<double> normals;             ///< Q x dim unit normals, outward from the owner
    std::vector<double> weights;             ///< Q: Gauss weight x face measure
    std::vector<std::int64_t> owner;         ///< Q: the cell n points out of
    std::vector<std::int64_t> neighbour;     ///< Q: cell on the other side, -1 on the domain boundary
    std::vector<double> volumes;             ///< n_cells: cell volumes (areas in 2D, lengths in 1D)
};

/// A regular node grid: node (i0, i1, i2) at origin + i * spacing, numbered in
/// C order (last index fastest), the order of numpy.ravel_multi_index.
struct BoxGrid {
    int dim = 3;
    std::array<Index, 3> shape{{1, 1, 1}};
    std::array<double, 3> spacing{{1.0, 1.0, 1.0}};
    std::array<double, 3> origin{{0.0, 0.0, 0.0}};
};

/// Gauss-Legendre points and weights on [-1, 1] (n = 1..6).
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w);

/// Box integration cells [x_L - s/2, x_L + s/2] clipped to the grid's bounding
/// box (half and quarter cells on its boundary), n_gauss^(dim-1) Gauss points
/// per face (SPEC.md §7.3, default 2 x 2). Each interior face appears once.
CellFaces box_cell_faces(const BoxGrid& grid, int n_gauss);

/// Check a CellFaces description (index ranges, finite data, volumes > 0, at least one
/// cell per node: more cells than nodes is sub-cell SCNI, every cell a smoothing domain).
void validate(const CellFaces& faces, Index n_nodes);

/// SCNI smoothed gradients: CSR n_cells x n_nodes with dim values per entry
/// (b~_1I, ..., b~_dI at x_L).
CsrRows smoothed_gradients(const ReproducingKernel& rk, const CellFaces& faces, int threads = 1);

}  // namespace myoscale::meshfree
