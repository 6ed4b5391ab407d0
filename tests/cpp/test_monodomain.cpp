// excitation/monodomain: SPEC.md §1.5 operators, bound and errors (GAL-1's 2/λ_max).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "myoscale/core/errors.hpp"
#include "myoscale/excitation/monodomain.hpp"

using namespace myoscale;
using namespace myoscale::excitation;
using Catch::Matchers::Contains;

namespace {

struct Grid1D {
    std::vector<double> nodes, support, lo, hi;
};

Grid1D grid_1d(int n, double h) {
    Grid1D g;
    for (int i = 0; i < n; ++i) {
        g.nodes.push_back(i * h);
        g.support.push_back(1.5 * h);
    }
    for (int i = 0; i + 1 < n; ++i) {
        g.lo.push_back(i * h);
        g.hi.push_back((i + 1) * h);
    }
    return g;
}

}  // namespace

TEST_CASE("Gauss-Legendre rules integrate polynomials of degree 2n - 1") {
    std::vector<double> x, w;
    for (int n : {1, 3, 8}) {
        gauss_legendre(n, x, w);
        for (int k = 0; k <= 2 * n - 1; ++k) {
            double s = 0.0;
            for (int i = 0; i < n; ++i) s += w[i] * std::pow(x[i], k);
            CHECK(s == Approx(k % 2 ? 0.0 : 2.0 / (k + 1)).margin(1e-14));
        }
    }
}

TEST_CASE("fibre triad is orthonormal and right-handed; D has the fibre-frame eigenpairs") {
    const double e1[3] = {0.6, 0.0, 0.8};
    double e2[3], e3[3], d[9];
    fibre_triad(e1, e2, e3);
    auto dot = [](const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
    CHECK(dot(e1, e2) == Approx(0.0).margin(1e-15));
    CHECK(dot(e2, e3) == Approx(0.0).margin(1e-15));
    CHECK(dot(e2, e2) == Approx(1.0));
    CHECK(e3[0] == Approx(e1[1] * e2[2] - e1[2] * e2[1]));
    MonodomainParameters p;
    rotated_conductivity(p, 3, e1, d);
    for (int i = 0; i < 3; ++i) {
        CHECK(d[i * 3] * e1[0] + d[i * 3 + 1] * e1[1] + d[i * 3 + 2] * e1[2] == Approx(p.d11 * e1[i]).margin(1e-15));
        CHECK(d[i * 3] * e2[0] + d[i * 3 + 1] * e2[1] + d[i * 3 + 2] * e2[2] == Approx(p.d22 * e2[i]).margin(1e-15));
    }
}

TEST_CASE("GAL-1: 1D consistent mass gives 2/lambda_max = 0.0506, lumped lambda h^2 = 2.87") {
    const auto g = grid_1d(41, 0.5);
    const meshfree::ReproducingKernel rk(g.nodes.data(), g.support.data(), 41, 1, meshfree::RKParameters{});
    const FhnParameters s1 = fhn_parameter_set("S1");
    MonodomainAssemblyOptions ao;
    ao.mass = MassKind::Consistent;
    const auto sys = assemble_monodomain(rk, g.lo.data(), g.hi.data(), 40, nullptr, 0, MonodomainParameters{}, ao);
    double total = 0.0;
    for (Index i = 0; i < sys.n_nodes; ++i) total += sys.lumped_mass[i];
    CHECK(total == Approx(20.0).epsilon(1e-12));
    MonodomainOptions o;
    const auto st = monodomain_stability(sys, s1, o);
    CHECK(2.0 / st.lambda_max == Approx(0.0506).margin(5e-5));
    ao.mass = MassKind::Lumped;
    const auto lumped = assemble_monodomain(rk, g.lo.data(), g.hi.data(), 40, nullptr, 0, MonodomainParameters{}, ao);
    CHECK(monodomain_stability(lumped, s1, o).lambda_max * 0.25 == Approx(2.87).margin(0.01));
    // a step above the forward-Euler bound is refused, naming it
    o.dt = 1.01 * monodomain_stability(lumped, s1, o).dt_bound;
    CHECK_THROWS_AS(monodomain_stability(lumped, s1, o), StabilityError);
}

TEST_CASE("monodomain input errors name the argument") {
    const auto g = grid_1d(11, 0.5);
    const meshfree::ReproducingKernel rk(g.nodes.data(), g.support.data(), 11, 1, meshfree::RKParameters{});
    MonodomainAssemblyOptions ao;
    const auto sys = assemble_monodomain(rk, g.lo.data(), g.hi.data(), 10, nullptr, 0, MonodomainParameters{}, ao);
    StimulusZone z;
    z.lo = {2.1};
    z.hi = {2.4};  // between the nodes at 2.0 and 2.5: no node inside
    CHECK_THROWS_WITH(zone_loads(rk, sys, g.lo.data(), g.hi.data(), {z}, 8, 1), Contains("contains no node"));
    MonodomainOptions o;
    o.t_end = 1.0;
    o.event_times = {0.5, 0.2};
    o.event_zones = {0, 0};
    CHECK_THROWS_WITH(monodomain_stability(sys, fhn_parameter_set("S1"), o), Contains("time order"));
    MonodomainParameters bad;
    bad.d22 = 0.0;
    CHECK_THROWS_WITH(assemble_monodomain(rk, g.lo.data(), g.hi.data(), 10, nullptr, 0, bad, ao), Contains("d22"));
}
