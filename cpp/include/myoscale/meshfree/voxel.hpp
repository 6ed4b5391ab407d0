// Meshfree discretization of a voxel mask (SPEC.md §7.3, §9.1): one RK node per
// voxel of the mask (its centre), SCNI box cells on the mask, and the
// neighbourhood-pattern cache that makes image models fast.
//
// Cells. The cell of the node at voxel c is the voxel box
// [x_c - s/2, x_c + s/2], clipped to the image's bounding box of voxel
// centres like box_cell_faces (SPEC.md §7.3: "boxes clipped to the image
// bounding box"; half and quarter cells on the image's outer slices). A face
// between two node voxels is an interior face (listed once, owner = the lower
// voxel, neighbour = the upper one, so both cells share its Gauss points); a
// face between a node voxel and a non-node voxel (or the image edge) is a
// boundary face with the outward normal of the node's cell. A full mask gives
// exactly box_cell_faces (same face points in the same order).
//
// Patterns (extension). With one support size per direction for every node, the
// RK shape functions at a point x depend only on the offsets of the nodes that
// cover x. The smoothed gradient row of cell L,
//   b~_iI(x_L) = (1/V_L) \oint_{dOmega_L} Psi_I n_i dGamma,
// depends only on the nodes within reach of its face points (voxel offsets o
// with |o_i| s_i < a_i + s_i / 2) and on the cell's own faces (which follow
// from the same offsets, plus whether L lies on the image's outer slices,
// where its box is clipped). Cells whose key — the bit set of occupied
// offsets in that window plus the 2 dim clipping flags — is equal have rows
// equal up to translation. Each distinct key is computed once, for its first
// cell, and copied to the others with the column indices shifted by the voxel
// offsets; the copies differ from a per-cell computation only by round-off
// (the translated coordinates round differently; tested to 1e-13). The same
// holds for Psi and grad Psi at the nodes (window |o_i| s_i < a_i, no flags).
//
// Node numbering: nodes are the mask's voxels in C order (last index fastest),
// the order of numpy.argwhere(mask).
#pragma once

#include <cstdint>
#include <vector>

#include "myoscale/core/types.hpp"
#include "myoscale/meshfree/csr.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

namespace myoscale::meshfree {

/// A voxel image grid (BoxGrid: shape, spacing, origin of voxel (0, 0, 0)'s
/// centre) and the mask of the voxels that are nodes (prod(shape) entries,
/// C order, nonzero = node).
struct VoxelMask {
    BoxGrid grid;
    std::vector<std::uint8_t> mask;
};

/// Check the grid (>= 2 voxels per direction, spacing > 0, finite origin) and
/// the mask size; InputError naming the problem. Returns the number of nodes
/// (InputError if the mask is empty).
Index validate(const VoxelMask& m);

/// Node number of every voxel (-1: not a node), C order.
std::vector<std::int64_t> voxel_node_numbers(const VoxelMask& m);

/// SCNI box cells on the mask (see the top of this file), n_gauss^(dim-1)
/// Gauss points per face.
CellFaces masked_box_cell_faces(const VoxelMask& m, int n_gauss);

/// A pattern-cached CSR result in final form (CsrPlanes: int32 indices, one array of nnz
/// values per component, so each becomes a scipy.sparse matrix without a copy or an index
/// conversion) and the number of distinct patterns.
struct PatternRows {
    CsrPlanes csr;
    Index n_patterns = 0;
};

/// SCNI smoothed gradients of the masked box cells (width dim), one
/// computation per distinct neighbourhood pattern. rk must hold the mask's
/// nodes (voxel centres, node order above) with one support size per
/// direction for all nodes (InputError otherwise).
PatternRows voxel_smoothed_gradients(const ReproducingKernel& rk, const VoxelMask& m, int n_gauss, int threads = 1);

/// Psi and grad Psi at the nodes (width 1 + dim, rows = nodes), one
/// computation per distinct pattern; same conditions on rk.
PatternRows voxel_node_shape_functions(const ReproducingKernel& rk, const VoxelMask& m, int threads = 1);

}  // namespace myoscale::meshfree
