// meshfree/voronoi: clipped Voronoi cells (SPEC.md §7.3, SCNI-1) on random nodes
// in an L-shaped domain (2D) and a cube (3D). Every node is passed as a
// candidate neighbour of every other (a superset of the Delaunay neighbours
// that Qhull supplies in Python), which gives the same cells.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"
#include "myoscale/meshfree/voronoi.hpp"

using namespace myoscale;
using namespace myoscale::meshfree;

namespace {

void add_box(VoronoiInput& in, const std::vector<double>& lo, const std::vector<double>& hi) {
    const int d = in.dim;
    for (int i = 0; i < d; ++i) {
        for (double s : {1.0, -1.0}) {
            for (int j = 0; j < d; ++j) in.plane_normals.push_back(j == i ? s : 0.0);
            in.plane_offsets.push_back(s > 0 ? hi[i] : -lo[i]);
        }
    }
    in.piece_indptr.push_back(static_cast<std::int64_t>(in.plane_offsets.size()));
}

void all_neighbours(VoronoiInput& in, Index n) {
    in.nbr_indptr = {0};
    for (Index I = 0; I < n; ++I) {
        for (Index J = 0; J < n; ++J)
            if (J != I) in.nbr_indices.push_back(J);
        in.nbr_indptr.push_back(static_cast<std::int64_t>(in.nbr_indices.size()));
    }
}

struct Errors {
    double volume = 0, sum_b = 0, sum_bx = 0;
};

Errors scni1(const VoronoiInput& in, const CellFaces& f, double radius) {
    const int d = in.dim;
    const Index n = static_cast<Index>(in.nodes.size()) / d;
    std::vector<double> support(n * d, radius);
    RKParameters p;
    p.support = SupportShape::Radial;
    const ReproducingKernel rk(in.nodes.data(), support.data(), n, d, p);
    const CsrRows b = smoothed_gradients(rk, f, 1);
    Errors e;
    for (double v : f.volumes) e.volume += v;
    for (Index L = 0; L < n; ++L)
        for (int i = 0; i < d; ++i) {
            double s = 0.0, sx[3] = {0, 0, 0};
            for (auto k = b.indptr[L]; k < b.indptr[L + 1]; ++k) {
                s += b.values[k * d + i];
                for (int j = 0; j < d; ++j) sx[j] += b.values[k * d + i] * in.nodes[b.indices[k] * d + j];
            }
            e.sum_b = std::max(e.sum_b, std::abs(s));
            for (int j = 0; j < d; ++j) e.sum_bx = std::max(e.sum_bx, std::abs(sx[j] - (i == j ? 1.0 : 0.0)));
        }
    return e;
}

}  // namespace

TEST_CASE("SCNI_1: Voronoi cells of random nodes in a 2D L-shape", "[meshfree][voronoi][SCNI-1]") {
    VoronoiInput in;
    in.dim = 2;
    in.piece_indptr = {0};
    add_box(in, {0, 0}, {1, 1});
    add_box(in, {1, 0}, {2, 1});
    add_box(in, {0, 1}, {1, 2});
    std::mt19937_64 gen(3);
    std::uniform_real_distribution<double> u(0.0, 2.0);
    while (in.nodes.size() < 2 * 60) {
        const double x = u(gen), y = u(gen);
        if (x <= 1.0 || y <= 1.0) in.nodes.insert(in.nodes.end(), {x, y});
    }
    all_neighbours(in, 60);
    const CellFaces f = voronoi_cell_faces(in);
    for (double v : f.volumes) CHECK(v > 0.0);
    const Errors e = scni1(in, f, 0.9);
    CHECK(e.volume == Approx(3.0).epsilon(1e-13));
    CHECK(e.sum_b < 1e-12);
    CHECK(e.sum_bx < 1e-12);
}

TEST_CASE("SCNI_1: Voronoi cells of random nodes in a cube", "[meshfree][voronoi][SCNI-1]") {
    VoronoiInput in;
    in.dim = 3;
    in.piece_indptr = {0};
    add_box(in, {0, 0, 0}, {1, 1, 1});
    std::mt19937_64 gen(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < 3 * 40; ++k) in.nodes.push_back(u(gen));
    all_neighbours(in, 40);
    const CellFaces f = voronoi_cell_faces(in);
    const Errors e = scni1(in, f, 0.8);
    CHECK(e.volume == Approx(1.0).epsilon(1e-13));
    CHECK(e.sum_b < 1e-12);
    CHECK(e.sum_bx < 1e-12);
}

TEST_CASE("Voronoi cells: a non-conforming decomposition and an empty cell are rejected", "[meshfree][voronoi]") {
    VoronoiInput in;
    in.dim = 2;
    in.piece_indptr = {0};
    add_box(in, {0, 0}, {1, 2});
    add_box(in, {1, 0}, {2, 1});  // meets the first piece along half of its face x = 1
    in.nodes = {0.2, 0.2, 0.5, 1.5, 1.5, 0.5, 0.7, 0.3};
    all_neighbours(in, 4);
    CHECK_THROWS_WITH(voronoi_cell_faces(in), Catch::Contains("conforming decomposition"));
    VoronoiInput box;
    box.dim = 2;
    box.piece_indptr = {0};
    add_box(box, {0, 0}, {1, 1});
    box.nodes = {0.2, 0.2, 0.8, 0.3, 0.5, 0.9, 5.0, 5.0};  // node 3 far outside: empty cell
    all_neighbours(box, 4);
    CHECK_THROWS_WITH(voronoi_cell_faces(box), Catch::Contains("node 3") && Catch::Contains("degenerate"));
}
