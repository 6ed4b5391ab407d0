"""Linear SCNI assemblies (SPEC.md §7.3): convergence on manufactured solutions,
the linear patch test (SCNI-1) and bad input."""
import numpy as np
import pytest

from myoscale import InputError
from myoscale.meshfree import (PolytopeDomain, RKApproximation, RKParameters, box_cells, grid_nodes,
                               scattered_nodes, voronoi_cells)

from _scni_linear import box_quadrature, lame_parameters, scni_discretization, solve_elasticity, solve_poisson

LEVELS = (8, 16, 32, 64)  # nodes per side - 1 on the unit square: three refinements


def grid_disc(m, dim=2):
    ns = grid_nodes((m + 1,) * dim, 1.0 / m)
    return scni_discretization(RKApproximation(ns), box_cells(ns))


def rates(errors):
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


# Poisson: -lap u = f with u = sin(2x + 0.5) cos(1.5y) + x^2 (Dirichlet data from u).
def u_p(x):
    return np.sin(2 * x[:, 0] + 0.5) * np.cos(1.5 * x[:, 1]) + x[:, 0] ** 2


def grad_u_p(x):
    return np.c_[2 * np.cos(2 * x[:, 0] + 0.5) * np.cos(1.5 * x[:, 1]) + 2 * x[:, 0],
                 -1.5 * np.sin(2 * x[:, 0] + 0.5) * np.sin(1.5 * x[:, 1])]


def f_p(x):
    return 6.25 * np.sin(2 * x[:, 0] + 0.5) * np.cos(1.5 * x[:, 1]) - 2.0


def test_poisson_manufactured_solution_converges_at_optimal_rates():
    l2, h1 = [], []
    for m in LEVELS:
        sol = solve_poisson(grid_disc(m), f_p, u_p)
        P, W = box_quadrature([0, 0], [1, 1], m, 3)
        l2.append(np.sqrt(W @ (sol.evaluate(P) - u_p(P)) ** 2))
        h1.append(np.sqrt(W @ ((sol.gradient(P) - grad_u_p(P)) ** 2).sum(axis=1)))
    r0, r1 = rates(l2), rates(h1)
    assert (r0 >= 1.8).all(), (l2, r0)   # measured 1.99, 1.99, 1.99
    assert (r1 >= 0.9).all(), (h1, r1)   # measured 1.05, 1.01, 1.00


# Elasticity (plane strain): u = (e^x sin y, e^y cos x) (harmonic), b = -(lambda + mu) grad div u.
E, NU = 100.0, 0.3  # N/cm^2, -


def u_e(x):
    return np.c_[np.exp(x[:, 0]) * np.sin(x[:, 1]), np.exp(x[:, 1]) * np.cos(x[:, 0])]


def grad_u_e(x):
    ex, ey = np.exp(x[:, 0]), np.exp(x[:, 1])
    return np.stack([np.c_[ex * np.sin(x[:, 1]), ex * np.cos(x[:, 1])],
                     np.c_[-ey * np.sin(x[:, 0]), ey * np.cos(x[:, 0])]], axis=1)


def b_e(x):
    lam, mu = lame_parameters(E, NU)
    ex, ey = np.exp(x[:, 0]), np.exp(x[:, 1])
    return -(lam + mu) * np.c_[ex * np.sin(x[:, 1]) - ey * np.sin(x[:, 0]), ex * np.cos(x[:, 1]) + ey * np.cos(x[:, 0])]


def test_elasticity_manufactured_solution_converges_at_optimal_rates():
    lam, mu = lame_parameters(E, NU)
    l2, en = [], []
    for m in LEVELS:
        sol = solve_elasticity(grid_disc(m), b_e, u_e, E, NU)
        P, W = box_quadrature([0, 0], [1, 1], m, 3)
        l2.append(np.sqrt(W @ ((sol.evaluate(P) - u_e(P)) ** 2).sum(axis=1)))
        H = sol.gradient(P) - grad_u_e(P)
        eps = 0.5 * (H + H.transpose(0, 2, 1))
        tr = np.trace(eps, axis1=1, axis2=2)
        energy = 2 * mu * (eps ** 2).sum(axis=(1, 2)) + lam * tr ** 2
        en.append(np.sqrt(W @ energy))
    r0, r1 = rates(l2), rates(en)
    assert (r0 >= 1.8).all(), (l2, r0)   # measured 1.91, 1.97, 1.99
    assert (r1 >= 0.9).all(), (en, r1)   # measured ~0.96, 0.98, 0.99


# --- patch tests (SPEC.md §7.3 SCNI-1: a linear field is reproduced exactly) -----------

def test_SCNI_1_linear_patch_test_on_grids_2d_3d(rng):
    for dim in (2, 3):
        disc = grid_disc(4, dim)
        x = disc.rk.nodeset.nodes
        a, c = rng.normal(size=dim), 0.7
        sol = solve_poisson(disc, None, lambda p: p @ a + c)
        assert np.abs(sol.coefficients - (x @ a + c)).max() < 1e-12
        A, t = 0.01 * rng.normal(size=(dim, dim)), rng.normal(size=dim)
        sol = solve_elasticity(disc, None, lambda p: p @ A.T + t, E, NU)
        assert np.abs(sol.coefficients - (x @ A.T + t)).max() < 1e-12


@pytest.mark.parametrize("dim", [2, 3])
def test_SCNI_1_linear_patch_test_on_random_nodes_in_l_shape(rng, dim):
    dom = PolytopeDomain.l_shape_2d() if dim == 2 else PolytopeDomain.l_shape_3d(depth=0.5)
    x = rng.uniform(0, 2, size=(4000, dim))
    x = x[dom.contains(x)][:200 if dim == 2 else 100]
    rk = RKApproximation(scattered_nodes(x, dilation=3.0), RKParameters(support="radial"))
    disc = scni_discretization(rk, voronoi_cells(x, dom))
    A, t = 0.01 * rng.normal(size=(dim, dim)), rng.normal(size=dim)
    exact = x @ A.T + t
    sol = solve_elasticity(disc, None, lambda p: p @ A.T + t, E, NU)
    # The discrete equations hold for the linear field to round-off ...
    resid = sol.stiffness @ exact.ravel() - sol.load
    assert np.abs(resid).max() < 1e-12 * np.abs(sol.load).max()
    # ... and the solve recovers it up to cond(K) (~1e8 on random nodes) x round-off.
    assert np.abs(sol.coefficients - exact).max() < 1e-7
    a = rng.normal(size=dim)
    sol = solve_poisson(disc, None, lambda p: p @ a + 1.0)
    assert np.abs(sol.stiffness @ (x @ a + 1.0) - sol.load).max() < 1e-12 * np.abs(sol.load).max()


def test_neumann_boundary_reproduces_linear_field():
    # u = 2x + y: u given on x = 0, the flux grad u . n on the rest of the boundary.
    disc = grid_disc(6)
    g = lambda p: 2 * p[:, 0] + p[:, 1]  # noqa: E731
    sol = solve_poisson(disc, None, g, dirichlet_where=lambda p: p[:, 0] < 1e-12,
                        flux=lambda p: disc.boundary_normals @ np.array([2.0, 1.0]))
    assert np.abs(sol.coefficients - g(disc.rk.nodeset.nodes)).max() < 1e-10


# --- bad input ---------------------------------------------------------------

def test_bad_field_shapes_and_parameters_are_rejected():
    disc = grid_disc(4)
    with pytest.raises(InputError, match=r"dirichlet\(x\) must return shape"):
        solve_poisson(disc, None, lambda p: np.zeros((len(p), 3)))
    with pytest.raises(InputError, match="non-finite"):
        solve_poisson(disc, lambda p: np.full(len(p), np.nan), u_p)
    with pytest.raises(InputError, match="poisson_ratio"):
        solve_elasticity(disc, None, u_e, E, 0.5)
    with pytest.raises(InputError, match="conductivity"):
        solve_poisson(disc, None, u_p, conductivity=0.0)
