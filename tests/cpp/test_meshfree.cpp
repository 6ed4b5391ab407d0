// meshfree/: B-spline kernels (SPEC.md §7.1), RK shape functions (§7.2, RK-1)
// and SCNI smoothed gradients on box cells (§7.3, SCNI-1).
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/core/interrupt.hpp"
#include "myoscale/meshfree/kernel.hpp"
#include "myoscale/meshfree/scni.hpp"
#include "myoscale/meshfree/shape_functions.hpp"

using namespace myoscale;
using namespace myoscale::meshfree;

namespace {

// The RK-1 grid: 9 x 3 x 3 nodes on [0, 4] x [0, 1] x [0, 1] (spacing 0.5), C order.
std::vector<double> rk1_nodes() {
    std::vector<double> x;
    for (int i = 0; i < 9; ++i)
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k) x.insert(x.end(), {0.5 * i, 0.5 * j, 0.5 * k});
    return x;
}

// Box cells of the RK-1 grid, 2 x 2 Gauss points per face.
CellFaces rk1_box_cells() {
    BoxGrid g;
    g.shape = {9, 3, 3};
    g.spacing = {0.5, 0.5, 0.5};
    return box_cell_faces(g, 2);
}

std::vector<double> uniform_points(int n, std::mt19937_64& gen) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<double> p;
    for (int q = 0; q < n; ++q) p.insert(p.end(), {4.0 * u(gen), u(gen), u(gen)});
    return p;
}

}  // namespace

TEST_CASE("kernels: cubic and quintic B-splines match SPEC §7.1 and are C1 with compact support", "[meshfree][kernel]") {
    CHECK(cubic_bspline(0.0).phi == Approx(2.0 / 3.0).epsilon(1e-15));
    CHECK(cubic_bspline(0.5).phi == Approx(2.0 / 3.0 - 1.0 + 0.5).epsilon(1e-15));
    CHECK(cubic_bspline(0.75).phi == Approx(4.0 / 3.0 - 3.0 + 4.0 * 0.5625 - 4.0 / 3.0 * 0.421875).epsilon(1e-14));
    CHECK(cubic_bspline(1.0).phi == 0.0);
    CHECK(cubic_bspline(1.3).phi == 0.0);
    CHECK(quintic_bspline(0.0).phi == Approx(243.0 - 6.0 * 32.0 + 15.0).epsilon(1e-15));
    CHECK(quintic_bspline(1.0).phi == 0.0);
    // Continuity of value and derivative across the breakpoints, and FD derivatives.
    const double h = 1e-6;
    for (double z : {0.2, 1.0 / 3.0, 0.5, 0.6, 2.0 / 3.0, 0.9}) {
        for (KernelKind k : {KernelKind::CubicBSpline, KernelKind::QuinticBSpline}) {
            const double fd = (bspline(k, z + h).phi - bspline(k, z - h).phi) / (2 * h);
            const double scale = bspline(k, 0.0).phi;
            CHECK(std::abs(bspline(k, z).dphi - fd) < 1e-6 * scale);
            CHECK(std::abs(bspline(k, z + 1e-12).phi - bspline(k, z - 1e-12).phi) < 1e-9 * scale);
        }
    }
}

TEST_CASE("kernels: box kernel is the product and its gradient matches finite differences", "[meshfree][kernel]") {
    const double dx[3] = {0.3, -0.7, 0.1}, a[3] = {1.0, 1.5, 0.8};
    double g[3];
    const double phi = box_kernel<3>(KernelKind::CubicBSpline, dx, a, g);
    CHECK(phi == Approx(cubic_bspline(0.3).phi * cubic_bspline(0.7 / 1.5).phi * cubic_bspline(0.125).phi));
    for (int i = 0; i < 3; ++i) {
        double p[3] = {dx[0], dx[1], dx[2]}, m[3] = {dx[0], dx[1], dx[2]};
        p[i] += 1e-6;
        m[i] -= 1e-6;
        const double fd = (box_kernel<3>(KernelKind::CubicBSpline, p, a, nullptr) -
                           box_kernel<3>(KernelKind::CubicBSpline, m, a, nullptr)) / 2e-6;
        CHECK(g[i] == Approx(fd).epsilon(1e-6));
    }
    double gr[2];
    const double d2[2] = {0.3, 0.4};
    CHECK(radial_kernel<2>(KernelKind::QuinticBSpline, d2, 1.0, gr) == Approx(quintic_bspline(0.5).phi));
    CHECK(gr[0] / gr[1] == Approx(0.75));
}

TEST_CASE("RK_1: reproducing conditions on the 9x3x3 grid to 1e-12 at random points", "[meshfree][RK-1]") {
    const auto nodes = rk1_nodes();
    const Index n = 81;
    std::vector<double> support(n * 3, 1.5 * 0.5);  // d = 1.5
    std::mt19937_64 gen(7);
    const auto pts = uniform_points(200, gen);
    for (auto kind : {KernelKind::CubicBSpline, KernelKind::QuinticBSpline}) {
        RKParameters p;
        p.kernel = kind;
        const ReproducingKernel rk(nodes.data(), support.data(), n, 3, p);
        const CsrRows c = rk.evaluate(pts.data(), 200, true, 1);
        REQUIRE(c.width == 4);
        double worst = 0.0;
        for (Index q = 0; q < 200; ++q) {
            double s = 0, sx[3] = {0, 0, 0}, sg[3] = {0, 0, 0}, sgx[3][3] = {{0}};
            for (auto e = c.indptr[q]; e < c.indptr[q + 1]; ++e) {
                const Index I = c.indices[e];
                const double* v = &c.values[e * 4];
                s += v[0];
                for (int i = 0; i < 3; ++i) {
                    sx[i] += v[0] * nodes[I * 3 + i];
                    sg[i] += v[1 + i];
                    for (int j = 0; j < 3; ++j) sgx[i][j] += v[1 + i] * nodes[I * 3 + j];
                }
            }
            worst = std::max(worst, std::abs(s - 1.0));
            for (int i = 0; i < 3; ++i) {
                worst = std::max(worst, std::abs(sx[i] - pts[q * 3 + i]));
                worst = std::max(worst, std::abs(sg[i]));
                for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(sgx[i][j] - (i == j ? 1.0 : 0.0)));
            }
        }
        CHECK(worst < 1e-12);
    }
}

TEST_CASE("RK: a singular moment matrix and a point outside every support throw InputError naming the point",
          "[meshfree][RK]") {
    const auto nodes = rk1_nodes();
    std::vector<double> small(81 * 3, 0.9 * 0.5);
    const ReproducingKernel rk(nodes.data(), small.data(), 81, 3, RKParameters{});
    const double on_node[3] = {1.0, 0.5, 0.5};
    CHECK_THROWS_AS(rk.evaluate(on_node, 1, true), InputError);
    CHECK_THROWS_WITH(rk.evaluate(on_node, 1, true), Catch::Contains("point 0") && Catch::Contains("larger support"));
    std::vector<double> ok(81 * 3, 0.75);
    const ReproducingKernel rk2(nodes.data(), ok.data(), 81, 3, RKParameters{});
    const double far[3] = {10.0, 0.5, 0.5};
    CHECK_THROWS_WITH(rk2.evaluate(far, 1, false), Catch::Contains("outside every nodal support"));
    std::vector<double> bad = nodes;
    bad[5] = NAN;
    CHECK_THROWS_WITH(ReproducingKernel(bad.data(), ok.data(), 81, 3, RKParameters{}), Catch::Contains("node 1"));
}

TEST_CASE("RK: with several bad points the first in input order is reported (points run in Z-curve order)",
          "[meshfree][RK]") {
    const auto nodes = rk1_nodes();
    std::vector<double> ok(81 * 3, 0.75);
    const ReproducingKernel rk(nodes.data(), ok.data(), 81, 3, RKParameters{});
    std::mt19937_64 gen(3);
    std::vector<double> p = uniform_points(300, gen);
    // point 2 far on the +x side (last along the Z-curve), point 5 far on the -x side (first)
    p[2 * 3] = 10.0;
    p[5 * 3] = -6.0;
    CHECK_THROWS_WITH(rk.evaluate(p.data(), 300, true), Catch::Contains("point 2 at"));
    CHECK_THROWS_WITH(rk.evaluate(p.data(), 300, false, 4), Catch::Contains("point 2 at"));
}

TEST_CASE("RK: each row holds exactly the nodes whose kernel is nonzero, also at the support's edge (brute force)",
          "[meshfree][RK]") {
    // The evaluation keeps a row's grid entries from a counting pass and evaluates them
    // later: the kept set must be the nodes with Phi > 0, where |x - x_I| = a (grid points
    // with integer dilation, Phi = 0) and |x - x_I| / a rounding to 1 are the edge cases.
    std::mt19937_64 gen(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (const SupportShape shape : {SupportShape::Box, SupportShape::Radial}) {
        const auto nodes = rk1_nodes();
        std::vector<double> a(81 * 3, 2.0 * 0.5);  // d = 2: nodes two spacings away lie on the edge
        if (shape == SupportShape::Radial)
            for (int I = 0; I < 81; ++I) a[I * 3] = a[I * 3 + 1] = a[I * 3 + 2] = 0.75 + 0.5 * u(gen);
        RKParameters prm;
        prm.support = shape;
        const ReproducingKernel rk(nodes.data(), a.data(), 81, 3, prm);
        std::vector<double> p(nodes.begin() + 3 * 30, nodes.begin() + 3 * 50);  // interior grid points
        for (int q = 0; q < 40; ++q) {  // points a node's support radius (or box half-width) away, mostly along x
            const int J = 27 + static_cast<int>(u(gen) * 27);  // x = 1.5 .. 2.5 of [0, 4]
            double d[3] = {q % 2 ? 1.0 : -1.0, 0.3 * (u(gen) - 0.5), 0.3 * (u(gen) - 0.5)}, r = 0.0;
            for (double v : d) r += v * v;
            for (int i = 0; i < 3; ++i)
                p.push_back(nodes[J * 3 + i] + (shape == SupportShape::Radial ? d[i] / std::sqrt(r) * a[J * 3] * (1.0 - 1e-16 * q)
                                                                               : (i == 0 ? d[0] * a[J * 3] : d[i])));
        }
        const Index P = static_cast<Index>(p.size() / 3);
        const CsrPlanes c = rk.evaluate_planes(p.data(), P, true, 1), c3 = rk.evaluate_planes(p.data(), P, true, 3);
        long on_edge = 0;
        for (Index q = 0; q < P; ++q) {
            std::vector<std::int32_t> want;
            for (int I = 0; I < 81; ++I) {
                double dx[3], g[3];
                for (int i = 0; i < 3; ++i) dx[i] = p[q * 3 + i] - nodes[I * 3 + i];
                const double phi = shape == SupportShape::Box ? box_kernel<3>(prm.kernel, dx, &a[I * 3], g)
                                                              : radial_kernel<3>(prm.kernel, dx, a[I * 3], g);
                if (phi > 0.0) want.push_back(I);
                bool edge = shape == SupportShape::Box;
                double r2 = 0.0;
                for (int i = 0; i < 3; ++i) {
                    edge = edge && std::abs(dx[i]) <= a[I * 3 + i];
                    r2 += dx[i] * dx[i];
                }
                if (shape == SupportShape::Box) {
                    bool any = false;
                    for (int i = 0; i < 3; ++i) any = any || std::abs(dx[i]) == a[I * 3 + i];
                    on_edge += edge && any;
                } else {
                    on_edge += std::abs(std::sqrt(r2) - a[I * 3]) < 1e-15;
                }
            }
            const std::vector<std::int32_t> got(c.indices.begin() + c.indptr[q], c.indices.begin() + c.indptr[q + 1]);
            REQUIRE(got == want);
        }
        INFO("nodes on a support's edge: " << on_edge);
        CHECK(on_edge >= (shape == SupportShape::Box ? 40 : 5));  // the edge cases occur
        // any thread count: the same arrays bit for bit
        REQUIRE(c3.indptr == c.indptr);
        REQUIRE(c3.indices == c.indices);
        for (int k = 0; k < 4; ++k) REQUIRE(c3.planes[k] == c.planes[k]);
    }
}

TEST_CASE("NodeGrid: a radial query visits every node whose ball covers the point, each once (brute force)",
          "[meshfree][RK]") {
    std::mt19937_64 gen(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int dim : {2, 3}) {
        const int n = dim == 2 ? 3000 : 6000;
        std::vector<double> x(n * dim), reach(n * dim);
        for (int I = 0; I < n; ++I) {
            const double a = 0.02 + 0.1 * u(gen) * u(gen);  // several support classes
            for (int i = 0; i < dim; ++i) {
                x[I * dim + i] = u(gen);
                reach[I * dim + i] = a;
            }
        }
        const NodeGrid grid(x.data(), n, dim, reach.data(), true), cube(x.data(), n, dim, reach.data(), false);
        std::vector<int> seen(n, 0);
        long visited = 0, in_cube = 0;
        for (int q = 0; q < 400; ++q) {
            // half the queries just inside the ball of a random node, in a random direction
            double p[3] = {0, 0, 0};
            if (q % 2 == 0) {
                for (int i = 0; i < dim; ++i) p[i] = 1.2 * u(gen) - 0.1;
            } else {
                const int J = static_cast<int>(u(gen) * n);
                double d[3] = {0, 0, 0}, r = 0.0;
                for (int i = 0; i < dim; ++i) { d[i] = u(gen) - 0.5; r += d[i] * d[i]; }
                for (int i = 0; i < dim; ++i) p[i] = x[J * dim + i] + d[i] / std::sqrt(r) * reach[J * dim] * (1.0 - 1e-14);
            }
            std::fill(seen.begin(), seen.end(), 0);
            grid.for_each_candidate(p, [&](Index I, const double* xI, const double* a) {
                ++seen[I];
                ++visited;
                for (int i = 0; i < dim; ++i) REQUIRE(xI[i] == x[I * dim + i]);
                REQUIRE(a[0] == reach[I * dim]);
            });
            cube.for_each_candidate(p, [&](Index, const double*, const double*) { ++in_cube; });
            for (int I = 0; I < n; ++I) {
                REQUIRE(seen[I] <= 1);
                double r2 = 0.0;
                for (int i = 0; i < dim; ++i) r2 += (p[i] - x[I * dim + i]) * (p[i] - x[I * dim + i]);
                if (r2 < reach[I * dim] * reach[I * dim]) REQUIRE(seen[I] == 1);
            }
        }
        // the bins outside the ball are skipped (measured: 0.89 of the candidates without
        // skipping in 2D, 0.78 in 3D, with bins of 2/3 of the reach)
        INFO("dim " << dim << ": " << visited << " candidates, " << in_cube << " without skipping");
        CHECK(static_cast<double>(visited) < (dim == 2 ? 0.95 : 0.85) * static_cast<double>(in_cube));
    }
}

TEST_CASE("SCNI_1: box cells of the RK-1 grid: volumes, sum b = 0 and sum b x = I per cell", "[meshfree][SCNI-1]") {
    const auto nodes = rk1_nodes();
    std::vector<double> support(81 * 3, 0.75);
    const ReproducingKernel rk(nodes.data(), support.data(), 81, 3, RKParameters{});
    const CellFaces f = rk1_box_cells();
    double vol = 0.0;
    for (double v : f.volumes) vol += v;
    CHECK(vol == Approx(4.0).epsilon(1e-14));
    CHECK(f.volumes[0] == Approx(0.25 * 0.25 * 0.25).epsilon(1e-14));  // corner: 1/8 of a 0.5^3 cell
    const CsrRows b = smoothed_gradients(rk, f, 1);
    double worst = 0.0;
    for (Index L = 0; L < 81; ++L)
        for (int i = 0; i < 3; ++i) {
            double s = 0.0, sx[3] = {0, 0, 0};
            for (auto e = b.indptr[L]; e < b.indptr[L + 1]; ++e) {
                s += b.values[e * 3 + i];
                for (int j = 0; j < 3; ++j) sx[j] += b.values[e * 3 + i] * nodes[b.indices[e] * 3 + j];
            }
            worst = std::max(worst, std::abs(s));
            for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(sx[j] - (i == j ? 1.0 : 0.0)));
        }
    CHECK(worst < 1e-12);
}

TEST_CASE("RK and SCNI: a pending interrupt stops the row loops with Interrupted", "[meshfree][RK]") {
    const auto nodes = rk1_nodes();
    std::vector<double> support(81 * 3, 0.75);
    const ReproducingKernel rk(nodes.data(), support.data(), 81, 3, RKParameters{});
    const CellFaces f = rk1_box_cells();
    request_interrupt();
    CHECK_THROWS_AS(rk.evaluate(nodes.data(), 81, true), Interrupted);
    CHECK_THROWS_AS(smoothed_gradients(rk, f, 1), Interrupted);
    clear_interrupt();
    CHECK(rk.evaluate(nodes.data(), 81, true).n_rows == 81);
    RKParameters bad;
    bad.rcond_min = 1.0;
    CHECK_THROWS_WITH(ReproducingKernel(nodes.data(), support.data(), 81, 3, bad), Catch::Contains("rcond_min"));
}
