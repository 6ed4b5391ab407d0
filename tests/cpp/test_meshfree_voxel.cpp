// meshfree/voxel: SCNI box cells on a voxel mask (SPEC.md §7.3, SCNI-1 on an
// irregular mask) and the neighbourhood-pattern cache (issue #13: pattern-cached
// shape functions and smoothed gradients equal the per-node ones to 1e-13).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"
#include "myoscale/meshfree/voxel.hpp"

using namespace myoscale;
using namespace myoscale::meshfree;

namespace {

// 7 x 6 x 5 voxels (spacing 0.3, 0.2, 0.25), minus the corner x >= 4, y >= 3
// (an L-shaped prism) and minus one interior voxel (a closed cavity).
VoxelMask l_mask_with_cavity() {
    VoxelMask m;
    m.grid.dim = 3;
    m.grid.shape = {7, 6, 5};
    m.grid.spacing = {0.3, 0.2, 0.25};
    m.grid.origin = {1.0, -2.0, 0.5};
    for (Index i = 0; i < 7; ++i)
        for (Index j = 0; j < 6; ++j)
            for (Index k = 0; k < 5; ++k) m.mask.push_back(!((i >= 4 && j >= 3) || (i == 2 && j == 2 && k == 2)));
    return m;
}

std::vector<double> mask_nodes(const VoxelMask& m) {
    std::vector<double> x;
    for (Index i = 0; i < m.grid.shape[0]; ++i)
        for (Index j = 0; j < m.grid.shape[1]; ++j)
            for (Index k = 0; k < m.grid.shape[2]; ++k)
                if (m.mask[(i * m.grid.shape[1] + j) * m.grid.shape[2] + k])
                    for (int a = 0; a < 3; ++a) x.push_back(m.grid.origin[a] + (a == 0 ? i : a == 1 ? j : k) * m.grid.spacing[a]);
    return x;
}

ReproducingKernel make_rk(const std::vector<double>& x, const VoxelMask& m, double d) {
    const Index n = static_cast<Index>(x.size() / 3);
    std::vector<double> support;
    for (Index I = 0; I < n; ++I)
        for (int a = 0; a < 3; ++a) support.push_back(d * m.grid.spacing[a]);
    return ReproducingKernel(x.data(), support.data(), n, 3, RKParameters{});
}

/// The component-major values of a PatternRows interleaved into a CsrRows.
CsrRows interleaved(const PatternRows& p) {
    CsrRows c;
    c.n_rows = p.csr.n_rows;
    c.n_cols = p.csr.n_cols;
    c.width = static_cast<int>(p.csr.planes.size());
    c.indptr.assign(p.csr.indptr.begin(), p.csr.indptr.end());
    c.indices.assign(p.csr.indices.begin(), p.csr.indices.end());
    c.values.resize(c.indices.size() * c.width);
    for (std::size_t e = 0; e < c.indices.size(); ++e)
        for (int w = 0; w < c.width; ++w) c.values[e * c.width + w] = p.csr.planes[w][e];
    return c;
}

/// Largest |A - B| over the union of the two CSR patterns, relative to max |A|.
double csr_difference(const CsrRows& A, const CsrRows& B) {
    REQUIRE(A.n_rows == B.n_rows);
    REQUIRE(A.width == B.width);
    double worst = 0.0, scale = 0.0;
    for (double v : A.values) scale = std::max(scale, std::abs(v));
    for (Index r = 0; r < A.n_rows; ++r) {
        std::vector<double> a(A.n_cols * A.width, 0.0);
        for (auto e = A.indptr[r]; e < A.indptr[r + 1]; ++e)
            for (int w = 0; w < A.width; ++w) a[A.indices[e] * A.width + w] += A.values[e * A.width + w];
        for (auto e = B.indptr[r]; e < B.indptr[r + 1]; ++e)
            for (int w = 0; w < A.width; ++w) a[B.indices[e] * A.width + w] -= B.values[e * B.width + w];
        for (double v : a) worst = std::max(worst, std::abs(v));
    }
    return worst / scale;
}

}  // namespace

TEST_CASE("SCNI_1: masked box cells on an L-shaped mask with a cavity: volumes, sum b = 0, sum b x = I "
          "and the integration constraint", "[meshfree][SCNI-1][voxel]") {
    const VoxelMask m = l_mask_with_cavity();
    const auto x = mask_nodes(m);
    const Index n = static_cast<Index>(x.size() / 3);
    REQUIRE(n == 7 * 6 * 5 - 3 * 3 * 5 - 1);
    const CellFaces f = masked_box_cell_faces(m, 2);
    // Domain: the voxel boxes clipped to the image's box of voxel centres
    // [1, 2.8] x [-2, -1] x [0.5, 1.5], minus the corner and the cavity's full voxel.
    const double box = 1.8 * 1.0 * 1.0, corner = (2.8 - 2.05) * (-1.0 - (-1.5)) * 1.0, cavity = 0.3 * 0.2 * 0.25;
    double vol = 0.0;
    for (double v : f.volumes) vol += v;
    CHECK(vol == Approx(box - corner - cavity).epsilon(1e-13));
    // d = 1.5 is too small for faces inside the image: a face half a voxel beyond the last
    // node layer is covered by that layer only (the next one is exactly 1.5 s away), so the
    // linear moment matrix is singular there. d = 2 covers it by two layers.
    CHECK_THROWS_WITH(smoothed_gradients(make_rk(x, m, 1.5), f, 1), Catch::Contains("singular"));
    for (double d : {2.0, 2.5}) {
        const ReproducingKernel rk = make_rk(x, m, d);
        const CsrRows b = smoothed_gradients(rk, f, 1);
        double worst = 0.0;
        std::vector<double> cell_sum(n * 3, 0.0), boundary(n * 3, 0.0);
        for (Index L = 0; L < n; ++L)
            for (int i = 0; i < 3; ++i) {
                double s = 0.0, sx[3] = {0, 0, 0};
                for (auto e = b.indptr[L]; e < b.indptr[L + 1]; ++e) {
                    const double v = b.values[e * 3 + i];
                    s += v;
                    for (int j = 0; j < 3; ++j) sx[j] += v * x[b.indices[e] * 3 + j];
                    cell_sum[b.indices[e] * 3 + i] += f.volumes[L] * v;
                }
                worst = std::max(worst, std::abs(s));
                for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(sx[j] - (i == j ? 1.0 : 0.0)));
            }
        CHECK(worst < 1e-12);
        // Integration constraint: sum_L V_L b~_I(x_L) = \oint_dOmega Psi_I n dGamma.
        std::vector<double> pts, nrm, wts;
        for (std::size_t q = 0; q < f.weights.size(); ++q)
            if (f.neighbour[q] < 0) {
                pts.insert(pts.end(), &f.points[q * 3], &f.points[q * 3] + 3);
                nrm.insert(nrm.end(), &f.normals[q * 3], &f.normals[q * 3] + 3);
                wts.push_back(f.weights[q]);
            }
        const CsrRows psi = rk.evaluate(pts.data(), static_cast<Index>(wts.size()), false, 1);
        for (Index q = 0; q < psi.n_rows; ++q)
            for (auto e = psi.indptr[q]; e < psi.indptr[q + 1]; ++e)
                for (int i = 0; i < 3; ++i) boundary[psi.indices[e] * 3 + i] += psi.values[e] * nrm[q * 3 + i] * wts[q];
        double ic = 0.0;
        for (Index k = 0; k < n * 3; ++k) ic = std::max(ic, std::abs(cell_sum[k] - boundary[k]));
        CHECK(ic < 1e-12);
    }
}

TEST_CASE("masked box cells: a full mask gives box_cell_faces; boundary faces face non-node voxels",
          "[meshfree][voxel]") {
    VoxelMask full;
    full.grid.dim = 2;
    full.grid.shape = {4, 3, 1};
    full.grid.spacing = {1.0, 1.0, 1.0};
    full.mask.assign(12, 1);
    const CellFaces f = masked_box_cell_faces(full, 2);
    Index inner = 0;
    for (auto nb : f.neighbour) inner += nb >= 0;
    CHECK(inner == 2 * (3 * 3 + 4 * 2));                       // the box_cells count (test_meshfree_scni.py)
    CHECK(static_cast<Index>(f.weights.size()) - inner == 2 * 2 * (4 + 3));
    full.mask[5] = 0;  // voxel (1, 2): its 4 faces become boundary faces of its neighbours (3 here: one is the edge)
    const CellFaces g = masked_box_cell_faces(full, 2);
    Index inner2 = 0;
    for (auto nb : g.neighbour) inner2 += nb >= 0;
    CHECK(inner2 == inner - 2 * 3);
    CHECK(static_cast<Index>(g.weights.size()) - inner2 == 2 * 2 * (4 + 3) - 2 + 2 * 3);
    VoxelMask empty = full;
    empty.mask.assign(12, 0);
    CHECK_THROWS_WITH(masked_box_cell_faces(empty, 2), Catch::Contains("mask is empty"));
}

TEST_CASE("pattern-cached shape functions and SCNI gradients equal the per-node ones to 1e-13",
          "[meshfree][voxel]") {
    const VoxelMask m = l_mask_with_cavity();
    const auto x = mask_nodes(m);
    const Index n = static_cast<Index>(x.size() / 3);
    for (double d : {2.0, 2.5}) {
        const ReproducingKernel rk = make_rk(x, m, d);
        const PatternRows sg = voxel_smoothed_gradients(rk, m, 2, 2);
        CHECK(csr_difference(smoothed_gradients(rk, masked_box_cell_faces(m, 2), 1), interleaved(sg)) < 1e-13);
        CHECK(sg.n_patterns <= n);  // (a small mask at d >= 2: nearly every cell is its own pattern)
        const PatternRows sf = voxel_node_shape_functions(rk, m, 2);
        CHECK(csr_difference(rk.evaluate(x.data(), n, true, 1), interleaved(sf)) < 1e-13);
        CHECK(sf.n_patterns <= sg.n_patterns);
    }
    // A long block: the interior is one pattern.
    VoxelMask big;
    big.grid.shape = {30, 8, 8};
    big.grid.spacing = {0.1, 0.1, 0.1};
    big.mask.assign(30 * 8 * 8, 1);
    const auto xb = mask_nodes(big);
    const ReproducingKernel rkb = make_rk(xb, big, 1.5);
    const PatternRows sgb = voxel_smoothed_gradients(rkb, big, 2, 1);
    CHECK(sgb.n_patterns == 3 * 3 * 3);  // per direction: low edge, interior, high edge (the window is +-1 voxel)
    // Wrong supports or nodes are refused.
    std::vector<double> sup(xb.size(), 0.15);
    sup[7] = 0.2;
    const ReproducingKernel uneven(xb.data(), sup.data(), static_cast<Index>(xb.size() / 3), 3, RKParameters{});
    CHECK_THROWS_WITH(voxel_smoothed_gradients(uneven, big, 2, 1), Catch::Contains("one support size"));
    CHECK_THROWS_WITH(voxel_smoothed_gradients(make_rk(x, m, 2.0), big, 2, 1), Catch::Contains("nodes but the mask"));
}
