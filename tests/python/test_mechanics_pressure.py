"""Follower pressure (issue 5): consistent tangent, the thick-walled cylinder against the
incompressible analytic solution, and bad input."""
import time

import numpy as np
import pytest
from scipy.optimize import brentq

import myoscale
from myoscale.mechanics import make_material
from myoscale.mechanics.solver import (MechanicsModel, NewtonOptions, Pressure, Traction, fixed, roller)
from myoscale.meshfree import PolytopeDomain, grid_nodes, scattered_nodes, voronoi_cells


# ----------------------------------------------------------------------------- helpers
def _block_model(material="mooney_rivlin_beam"):
    nodes = grid_nodes((4, 3, 3), 0.5, dilation=1.5)
    return MechanicsModel(nodes, make_material(material))


def _right(x):
    return np.isclose(x[:, 0], 1.5)


def _left(x):
    return np.isclose(x[:, 0], 0.0)


def _tangent_fd_error(model, u, load, h=1e-6, columns=None):
    R, K, _ = model.assemble(u, load)
    K = K.toarray()
    n = K.shape[0]
    cols = range(n) if columns is None else columns
    worst = 0.0
    for j in cols:
        du = np.zeros(n)
        du[j] = h
        Rp, _, _ = model.assemble(u + du.reshape(-1, 3), load, tangent=False)
        Rm, _, _ = model.assemble(u - du.reshape(-1, 3), load, tangent=False)
        worst = max(worst, np.abs((Rp - Rm) / (2 * h) - K[:, j]).max())
    return worst, np.abs(K).max(), np.abs(K - K.T).max()


# ----------------------------------------------------------------------------- consistency
def test_pressure_at_rest_equals_the_dead_traction_minus_p_n():
    """At u = 0, cof(F) N = N: the follower load is the dead traction -p N."""
    m = _block_model()
    conds = [fixed(_left, name="left")]
    m.problem(conds, pressures=[Pressure(_right, 2.5)])
    Rp, _, _ = m.assemble(np.zeros((m.n_nodes, 3)), load=0.4, tangent=False)
    m.problem(conds, tractions=[Traction(_right, [-2.5, 0.0, 0.0])])
    Rt, _, _ = m.assemble(np.zeros((m.n_nodes, 3)), load=0.4, tangent=False)
    assert np.abs(Rp - Rt).max() <= 1e-13 * np.abs(Rt).max()
    # total force: p x area 1 x load factor, along -x
    assert -Rp.reshape(-1, 3).sum(axis=0) == pytest.approx([-1.0, 0.0, 0.0], abs=1e-12)


def test_pressure_tangent_matches_finite_differences_of_the_residual():
    m = _block_model()
    rng = np.random.default_rng(5)
    u = 0.08 * rng.uniform(-1, 1, (m.n_nodes, 3))
    m.problem([fixed(_left, name="left")])
    _, K0, _ = m.assemble(u, 0.7)
    # pressure on every boundary face but the fixed one: a non-symmetric tangent
    m.problem([fixed(_left, name="left")], pressures=[Pressure(lambda x: ~np.isclose(x[:, 0], 0.0), 3.0)])
    worst, kmax, asym = _tangent_fd_error(m, u, 0.7, columns=range(0, 3 * m.n_nodes, 2))
    _, K, _ = m.assemble(u, 0.7)
    Kp = (K - K0).toarray()  # the pressure tangent alone
    assert asym > 0.05 * np.abs(Kp).max()  # the follower tangent is not symmetric
    assert worst <= 1e-6 * kmax


def test_pressure_newton_uses_umfpack_and_refuses_cholesky():
    m = _block_model()
    conds = [fixed(_left, name="left")]
    res = m.solve(conds, pressures=[Pressure(_right, 4.0)], options=NewtonOptions(load_steps=4))
    assert res.converged, res.message
    assert "umfpack" in res.linear_backend
    assert res.step_iterations.max() <= 8
    # equilibrium: the reaction at the fixed end balances the current pressure force
    assert res.reactions["left"][-1][0] > 0.0
    with pytest.raises(myoscale.InputError, match="non-symmetric"):
        m.solve(conds, pressures=[Pressure(_right, 4.0)],
                options=NewtonOptions(load_steps=2, linear_solver="cholmod"))


# ----------------------------------------------------------------------------- thick cylinder
def incompressible_cylinder_pressure(a, A, B, mu):
    """Internal pressure of a plane-strain incompressible neo-Hookean tube, reference radii
    A < B, deformed inner radius a: r^2 = R^2 + a^2 - A^2, sigma_thth - sigma_rr =
    mu (lam^2 - lam^-2) with lam = r/R, p = int_a^b (sigma_thth - sigma_rr)/r dr, i.e.
    p = mu [ln(B/A) - ln(b/a) + (c/2)(1/a^2 - 1/b^2)], c = a^2 - A^2, b^2 = B^2 + c."""
    c = a * a - A * A
    b = np.sqrt(B * B + c)
    return mu * (np.log(B / A) - np.log(b / a) + 0.5 * c * (1.0 / a**2 - 1.0 / b**2))


def solve_pressurized_quarter(model, A, h, p):
    """The quarter cylinder slab under inner pressure p: symmetry rollers on x = 0 and y = 0, plane
    strain (u_z = 0 on z = 0 and z = h), follower pressure on the inner faces r = A (not on the z
    faces of the inner cells); 4 load steps. Returns the converged SolveResult."""
    tol = 1e-9

    def inner(xq):
        rq = np.hypot(xq[:, 0], xq[:, 1])
        return (rq <= A * (1 + tol)) & (xq[:, 2] > tol) & (xq[:, 2] < h - tol)

    conds = [roller(lambda q: np.abs(q[:, 0]) < tol, "x", name="x0"),
             roller(lambda q: np.abs(q[:, 1]) < tol, "y", name="y0"),
             roller(lambda q: (np.abs(q[:, 2]) < tol) | (np.abs(q[:, 2] - h) < tol), "z", name="z")]
    res = model.solve(conds, pressures=[Pressure(inner, p)],
                      options=NewtonOptions(load_steps=4, threads=1, store_states=False))
    assert res.converged, res.message
    return res


def incompressible_inner_radius(p, A, B, mu):
    return brentq(lambda a: incompressible_cylinder_pressure(a, A, B, mu) - p, A, 50.0 * A, xtol=1e-14)


def quarter_annulus(A, B, n_r, n_theta, h):
    """Polar-grid nodes in two layers z = 0, h and the quarter annulus as convex sector
    pieces (inner and outer boundaries are the polygons through the boundary nodes)."""
    r = np.linspace(A, B, n_r)
    th = np.linspace(0.0, 0.5 * np.pi, n_theta)
    R, T, Z = np.meshgrid(r, th, [0.0, h], indexing="ij")
    x = np.stack([R * np.cos(T), R * np.sin(T), Z], axis=-1).reshape(-1, 3)
    x[np.abs(x) < 1e-14] = 0.0
    return x, PolytopeDomain.annular_sector(A, B, th, h)


def test_follower_pressure_thick_cylinder_matches_incompressible_analytic():
    """Plane-strain thick-walled tube A = 1, B = 2 cm, neo-Hookean (Mooney-Rivlin C01 = 0,
    mu = 1 N/cm^2) with K = 1e3 mu, internal follower pressure p = 0.28 mu: inner radius
    +25.5 % (incompressible), visibly nonlinear (the linear incompressible response
    p A B^2 / (2 mu (B^2 - A^2)) is +18.7 %). A quarter annulus (8 x 13 polar-grid nodes in
    two z layers, Voronoi cells, d = 2) with symmetry rollers on x = 0 and y = 0 and u_z = 0
    on both z faces. The inner-radius displacement must be within 2 % of the incompressible
    analytic value (issue 5). Measured: 0.42 % (108 nodes: 0.83 %, 374 nodes: 0.39 %; the
    K = 1e3 mu compressibility accounts for part of it)."""
    t_start = time.perf_counter()
    A, B, mu = 1.0, 2.0, 1.0
    K = 1e3 * mu
    p = 0.28 * mu
    n_r, n_theta = 8, 13
    h = (B - A) / (n_r - 1)
    x, dom = quarter_annulus(A, B, n_r, n_theta, h)
    nodes = scattered_nodes(x, dilation=2.0)
    cells = voronoi_cells(nodes, dom)
    mat = make_material("mooney_rivlin", {"C10": 0.5 * mu, "C01": 0.0, "K": K})
    model = MechanicsModel(nodes, mat, cells=cells)
    res = solve_pressurized_quarter(model, A, h, p)
    on_inner = np.isclose(np.hypot(x[:, 0], x[:, 1]), A)
    xi = x[on_inner]
    uh = model.rk.shape_functions(xi, gradients=False).psi @ res.u
    ur = np.einsum("ij,ij->i", uh[:, :2], xi[:, :2]) / np.hypot(xi[:, 0], xi[:, 1])
    a_exact = incompressible_inner_radius(p, A, B, mu)
    u_exact = a_exact - A
    err = abs(ur.mean() - u_exact) / u_exact
    elapsed = time.perf_counter() - t_start
    print(f"thick cylinder: {x.shape[0]} nodes, u_r(A) RK {ur.mean():.5f} (min {ur.min():.5f}, max {ur.max():.5f}) "
          f"vs incompressible {u_exact:.5f}: error {100 * err:.2f} %, {elapsed:.1f} s")
    assert u_exact >= 0.2 * A  # the nonlinear regime the issue asks for
    assert err <= 0.02
    # The load follows the surface: the x-reaction of the plane x = 0 balances the pressure
    # on the current inner wall, p h y_top with y_top the deformed height of the wall's end
    # at (0, A) (a dead load on the reference wall would give p h A, 25 % less).
    top = on_inner & (np.abs(x[:, 0]) < 1e-9)
    y_top = float(np.mean(xi[top[on_inner], 1] + uh[top[on_inner], 1]))
    rx = res.reactions["x0"][-1][0]
    print(f"x-reaction {rx:.6f} vs -p h y_top {-p * h * y_top:.6f}")
    assert rx == pytest.approx(-p * h * y_top, rel=5e-3)


# ----------------------------------------------------------------------------- bad input
def test_pressure_bad_input_is_rejected_clearly():
    m = _block_model()
    conds = [fixed(_left, name="left")]
    with pytest.raises(myoscale.InputError, match="selects no boundary face"):
        m.problem(conds, pressures=[Pressure(lambda x: x[:, 0] > 10.0, 1.0)])
    with pytest.raises(myoscale.InputError, match="non-finite"):
        m.problem(conds, pressures=[Pressure(_right, float("nan"))])
    with pytest.raises(myoscale.InputError, match="non-finite"):
        m.problem(conds, pressures=[Pressure(_right, lambda x: np.full(x.shape[0], np.inf))])
    with pytest.raises(myoscale.InputError, match="must return shape"):
        m.problem(conds, pressures=[Pressure(_right, lambda x: np.ones((x.shape[0], 3)))])
    with pytest.raises(myoscale.InputError, match="value must be a number"):
        m.problem(conds, pressures=[Pressure(_right, [1.0, 2.0])])
    with pytest.raises(myoscale.InputError, match="one bool per point"):
        m.problem(conds, pressures=[Pressure(lambda x: x[:, 0], 1.0)])
    with pytest.raises(myoscale.InputError, match="pass it as pressures"):
        m.problem(conds, tractions=[Pressure(_right, 1.0)])
    with pytest.raises(myoscale.InputError, match="pass it as tractions"):
        m.problem(conds, pressures=[Traction(_right, [1.0, 0.0, 0.0])])
    with pytest.raises(myoscale.InputError, match="must be a Pressure"):
        m.problem(conds, pressures=[3.0])
