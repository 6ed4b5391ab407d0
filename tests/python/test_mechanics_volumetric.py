"""Mechanics part 5 (issue 16): the volumetric treatment of SCNI sub-cells (C++
myoscale/mechanics/volumetric.hpp; MechanicsModel(..., volumetric="auto")): the dilatation of the
node's whole cell, the isochoric part on the sub-cells. Consistent tangent, SPD Newton matrix,
reduction to one-point SCNI, patch test, the default and its warning, and the cross-check of a
nearly incompressible cantilever against a scikit-fem Q2 solution."""
import warnings

import numpy as np
import pytest

import myoscale
from myoscale import _core
from myoscale.mechanics import make_material
from myoscale.mechanics.solver import MechanicsModel, NewtonOptions, Traction, fixed, prescribed, roller
from myoscale.meshfree import grid_nodes

MR = {"C10": 10.0, "C01": 10.0, "K": 1e3}  # K / mu = 25


def _left(x):
    return np.isclose(x[:, 0], 0.0)


def _small(volumetric="auto", subcells=(1, 1, 2), law="mooney_rivlin", params=MR):
    nodes = grid_nodes((4, 2, 3), 0.5, dilation=1.6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return MechanicsModel(nodes, make_material(law, params), subcells=subcells, volumetric=volumetric)


def _fd_error(model, u, h=1e-6):
    R, K, _ = model.assemble(u, 1.0)
    K = K.toarray()
    n = K.shape[0]
    worst = 0.0
    for j in range(n):
        du = np.zeros(n)
        du[j] = h
        Rp, _, _ = model.assemble(u + du.reshape(-1, 3), 1.0, tangent=False)
        Rm, _, _ = model.assemble(u - du.reshape(-1, 3), 1.0, tangent=False)
        worst = max(worst, np.abs((Rp - Rm) / (2 * h) - K[:, j]).max())
    return worst, K


# ----------------------------------------------------------------------------- consistency
def test_volumetric_tangent_matches_finite_differences_and_is_symmetric():
    m = _small()
    assert m.volumetric
    m.problem([fixed(_left, name="left")])
    assert "volumetric (coarse-cell dilatation)" in m._core_problem.terms
    u = 0.05 * np.random.default_rng(1).uniform(-1, 1, (m.n_nodes, 3))
    worst, K = _fd_error(m, u)
    kmax = np.abs(K).max()
    assert worst <= 1e-6 * kmax  # measured 2.7e-11
    assert np.abs(K - K.T).max() <= 1e-13 * kmax
    # the treatment changes the tangent (it is not a no-op with sub-cells)
    m0 = _small(volumetric=False)
    m0.problem([fixed(_left, name="left")])
    _, K0, _ = m0.assemble(u, 1.0)
    assert np.abs(K - K0.toarray()).max() > 1e-3 * kmax


def test_volumetric_spd_newton_matrix_is_positive_definite():
    """K+ = sum_L b (A_L - A_vol,L)+ b V_L + sum_c V_c K_c dJ_c (x) dJ_c + penalty: PD, also at a
    state where the exact tangent has negative eigenvalues (compression with shear)."""
    m = _small()
    m.problem([fixed(_left, name="left")])
    x = m.nodeset.nodes
    u = np.zeros((m.n_nodes, 3))
    u[:, 0] = -0.3 * x[:, 0] + 0.2 * x[:, 2]
    u += 0.03 * np.random.default_rng(2).uniform(-1, 1, u.shape)
    Kp, cells = m.projected_tangent(u)
    _, K, _ = m.assemble(u, 1.0)
    ev_exact = np.linalg.eigvalsh(0.5 * (K.toarray() + K.toarray().T))
    ev = np.linalg.eigvalsh(Kp.toarray())
    assert ev_exact.min() < 0.0 and cells > 0
    assert ev.min() > 0.0
    assert np.abs(Kp - Kp.T).max() <= 1e-12 * np.abs(Kp).max()


def test_one_point_scni_is_unchanged_bit_for_bit():
    """One cell per node: "auto" and True leave the problem as it was (the coarse cell is the
    cell); the term itself is zero there to round-off."""
    conds = [fixed(_left, name="left")]
    u = 0.05 * np.random.default_rng(3).uniform(-1, 1, (24, 3))
    ref = _small(volumetric=False, subcells=1)
    ref.problem(conds)
    R0, K0, _ = ref.assemble(u, 1.0)
    for choice in ("auto", True):
        m = _small(volumetric=choice, subcells=1)
        assert m.volumetric is False
        m.problem(conds)
        R, K, _ = m.assemble(u, 1.0)
        assert np.array_equal(R, R0) and np.array_equal(K.toarray(), K0.toarray())
    _core.add_volumetric_term(ref._core_problem, np.arange(24, dtype=np.int64))
    R, K, _ = ref.assemble(u, 1.0)
    assert np.abs(R - R0).max() <= 1e-12 * np.abs(R0).max()
    assert np.abs(K - K0).max() <= 1e-12 * np.abs(K0).max()


def test_volumetric_patch_test_reproduces_a_homogeneous_deformation():
    """u = H X (F homogeneous, so F_bar = F in every cell): the internal force with the treatment
    equals the one without it to round-off and vanishes at the interior nodes, i.e. u = H X is
    the discrete equilibrium solution for its own boundary forces (sub-cells in all three
    directions). (A Newton solve with penalty boundary values reproduces it only to the penalty
    error, about 3e-3 relative here, with or without the treatment.)"""
    nodes = grid_nodes((4, 4, 4), 0.25, dilation=1.6)
    m = MechanicsModel(nodes, make_material("mooney_rivlin", MR), subcells=2)
    m0 = MechanicsModel(nodes, make_material("mooney_rivlin", MR), subcells=2, volumetric=False)
    assert m.volumetric and not m0.volumetric
    Hm = np.array([[0.05, 0.02, -0.01], [0.0, -0.03, 0.02], [0.01, 0.0, 0.04]])
    x = nodes.nodes
    on_boundary = lambda q: np.any(np.isclose(q, 0.0) | np.isclose(q, 0.75), axis=1)  # noqa: E731
    for model in (m, m0):
        model.problem([prescribed(on_boundary, lambda q: q @ Hm.T, name="patch")])
    R, K, _ = m.assemble(x @ Hm.T, 1.0)
    R0, K0, _ = m0.assemble(x @ Hm.T, 1.0)
    scale = np.abs(R).max()
    assert np.abs(R - R0).max() <= 1e-12 * scale
    # R (the penalty force is zero: u^h = g on the boundary) = the nodal force of the boundary
    # tractions P N of the homogeneous stress
    P = make_material("mooney_rivlin", MR).evaluate((np.eye(3) + Hm)[None]).P[0]
    faces = []
    for axis in range(3):
        for side, sign in ((0.0, -1.0), (0.75, 1.0)):
            N = np.zeros(3)
            N[axis] = sign
            faces.append(Traction(lambda q, a=axis, s=side: np.isclose(q[:, a], s), tuple(P @ N)))
    f = m.external_forces(faces)
    assert np.abs(R.reshape(-1, 3) - f).max() <= 1e-12 * scale
    assert np.abs(K - K0).max() > 1e-3 * np.abs(K0).max()  # the tangents differ: the treatment is on


# ----------------------------------------------------------------------------- the user-facing rule
def test_auto_turns_the_treatment_on_for_sub_cells_with_decoupled_laws_and_warns_otherwise():
    nodes = grid_nodes((4, 2, 3), 0.5, dilation=1.6)
    stiff = make_material("mooney_rivlin", {"C10": 10.0, "C01": 10.0, "K": 1e4})  # K / mu = 250
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert MechanicsModel(nodes, stiff, subcells=(1, 1, 2)).volumetric is True
        assert MechanicsModel(nodes, stiff).volumetric is False  # one-point: nothing to do
        # a compressible material (K / mu = 0.67): auto keeps plain sub-cells; off: no warning
        assert MechanicsModel(nodes, "mooney_rivlin_beam", subcells=(1, 1, 2)).volumetric is False
        assert MechanicsModel(nodes, "mooney_rivlin_beam", subcells=(1, 1, 2), volumetric=False).volumetric is False
        assert MechanicsModel(nodes, "mooney_rivlin_beam", subcells=(1, 1, 2), volumetric=True).volumetric is True
    with pytest.warns(UserWarning, match=r"K/mu = 250 > 100.*volumetric=False"):
        MechanicsModel(nodes, stiff, subcells=(1, 1, 2), volumetric=False)
    nh = make_material("neo_hookean", {"mu": 1.0, "lambda": 1e3})
    with pytest.warns(UserWarning, match="mooney_rivlin"):  # auto cannot help: says which laws can
        assert MechanicsModel(nodes, nh, subcells=(1, 1, 2)).volumetric is False
    with pytest.raises(myoscale.InputError, match=r"volumetric.*neo_hookean.*blemker_muscle.*mooney_rivlin"):
        MechanicsModel(nodes, nh, subcells=(1, 1, 2), volumetric=True)


def test_stress_outputs_carry_the_coarse_cell_pressure():
    """cauchy_stress: the sub-cells' mean stress is U'(J of the node's cell), equal in the
    sub-cells of one node; nodal_stress averages them and smooths with the RK functions (walls=False:
    a homogeneous state is reproduced exactly; by default the free-face traction is imposed)."""
    m = _small()
    m.problem([fixed(_left, name="left")])
    u = 0.05 * np.random.default_rng(4).uniform(-1, 1, (m.n_nodes, 3))
    s = m.cauchy_stress(u)
    F = m.deformation_gradients(u)
    m0 = _small(volumetric=False)
    s0 = m0.cauchy_stress(u)
    dev = lambda a: a - np.trace(a, axis1=1, axis2=2)[:, None, None] / 3 * np.eye(3)  # noqa: E731
    np.testing.assert_allclose(dev(s), dev(s0), atol=1e-12 * np.abs(s0).max())
    Fc = np.zeros((m.n_nodes, 3, 3))
    np.add.at(Fc, m.cell_node, F * m.cells.volumes[:, None, None])
    Fc /= np.bincount(m.cell_node, weights=m.cells.volumes)[:, None, None]
    Jc = np.linalg.det(Fc)[m.cell_node]
    vol0 = np.trace(s0, axis1=1, axis2=2) / 3 - 1e3 * (np.linalg.det(F) - 1.0)
    np.testing.assert_allclose(np.trace(s, axis1=1, axis2=2) / 3, vol0 + 1e3 * (Jc - 1.0), rtol=0,
                               atol=1e-10 * np.abs(s).max())
    Hm = np.array([[0.05, 0.02, 0.0], [0.0, -0.03, 0.02], [0.01, 0.0, 0.04]])
    xh = m.nodeset.nodes @ Hm.T
    sh = m.nodal_stress(xh, walls=False)
    assert sh.shape == (m.n_nodes, 3, 3)
    np.testing.assert_allclose(sh, np.broadcast_to(m.cauchy_stress(xh)[0], sh.shape), rtol=1e-10, atol=1e-12)
    # walls=True (default): on the free face x = 1.5 sigma n = 0 (n = F^-T e_x), at its corners on
    # the y and z faces too; the left face is fixed (nothing known there)
    sw = m.nodal_stress(xh)
    Fh = np.eye(3) + Hm
    for axis, side in ((0, 1.5), (1, 0.5), (2, 1.0)):
        on = np.isclose(m.nodeset.nodes[:, axis], side)
        nrm = np.linalg.inv(Fh).T[:, axis]
        assert np.abs(np.einsum("nij,j->ni", sw[on], nrm)).max() <= 1e-12 * np.abs(sh).max()
        assert np.abs(np.einsum("nij,j->ni", sh[on], nrm)).max() >= 0.01 * np.abs(sh).max()  # it was not zero


# ----------------------------------------------------------------------------- FE cross-check
C10, C01, K_BULK = 10.0, 10.0, 1e4  # K / mu = 250 (mu = 2 (C10 + C01) = 40)
MU = 2.0 * (C10 + C01)
E_MOD = 9.0 * K_BULK * MU / (3.0 * K_BULK + MU)
BEAM_L, BEAM_H = 20.0, 1.0


def _fe_cantilever(nx, ny, ks):
    """Plane-strain Q2 cantilever (scikit-fem, _skfem_reference's total-Lagrangian Newton pieces):
    x = 0 clamped, dead shear traction -P/H e_y on x = L, P = k E I / L^2; tip (L, H/2) (u/L, v/L)."""
    from skfem import FacetBasis, LinearForm, MeshQuad
    from _skfem_reference import PlaneStrainFE, mooney_rivlin_pk1, solve_condensed

    mesh = MeshQuad.init_tensor(np.linspace(0.0, BEAM_L, nx + 1), np.linspace(0.0, BEAM_H, ny + 1))
    fe = PlaneStrainFE(mesh, lambda F: mooney_rivlin_pk1(F, C10, C01, K_BULK, block=2))
    D = np.unique(np.concatenate([fe.dofs(lambda x: np.isclose(x[0], 0.0), c) for c in (0, 1)]))
    free = np.setdiff1d(np.arange(fe.n_dofs), D)
    tip_face = FacetBasis(mesh, fe.basis.elem, facets=mesh.facets_satisfying(lambda x: np.isclose(x[0], BEAM_L)),
                          intorder=4)

    @LinearForm
    def shear(v, w):
        return -v[1] / BEAM_H

    f1 = shear.assemble(tip_face)
    tip = fe.vertex_dofs([BEAM_L, 0.5 * BEAM_H])
    u = np.zeros(fe.n_dofs)
    out = {}
    for k in ks:
        P = k * E_MOD * BEAM_H ** 3 / 12.0 / BEAM_L ** 2
        for _ in range(30):
            Pk, A = fe._stress(u)
            R = fe._residual.assemble(fe.basis, P=Pk) - P * f1
            du = solve_condensed(fe._tangent.assemble(fe.basis, A=A), -R, D, np.zeros(fe.n_dofs))
            u = fe._backtrack(u, du)
            if np.abs(du[free]).max() <= 1e-10 * np.abs(u).max():
                break
        else:
            raise RuntimeError(f"FE Newton did not converge at k = {k}")
        out[k] = (-u[tip[0]] / BEAM_L, -u[tip[1]] / BEAM_L)
    return out


def test_volumetric_nl3_geometry_at_K_1e4_matches_q2_finite_elements():
    """The NL-3 geometry (20 x 1 cm, plane strain, x = 0 clamped, dead tip shear P = k E I / L^2)
    with a nearly incompressible Mooney-Rivlin material, C10 = C01 = 10, K = 10^4 (K / mu = 250).

    Reference: scikit-fem Q2 (biquadratic, displacement only) on 80 x 4 elements, 4 load steps.
    Q2's own error at K / mu = 250 (it locks mildly): against 160 x 8 elements, -0.37 % / -0.35 %
    in v/L and -0.61 % / -0.58 % in u/L at k = 0.5 / 1 (measured; 40 x 2: -1.3 % / -2.1 %).
    RK: 81 x 2 x 5 nodes (spacing 0.25, d = 1.65), sub-cells (1, 1, 2) with the volumetric treatment
    (the default), 2 load steps. Within 2 % (v) and 3 % (u) of the reference (issue 16); measured
    against 160 x 8 Q2: -0.73 % / -1.4 %. The NL-3 nodes themselves (161 x 2 x 9, spacing 0.125),
    measured outside the suite: +0.09 % / +0.14 % at k = 0.5, +0.08 % / +0.13 % at k = 1 with the
    treatment; -8.7 % / -16.7 % and -8.0 % / -15.8 % with sub-cells and no treatment (locking);
    +1.6 % / +3.2 % and +1.5 % / +3.0 % with one-point SCNI."""
    fe = _fe_cantilever(80, 4, (0.25, 0.5, 0.75, 1.0))
    mat = make_material("mooney_rivlin", {"C10": C10, "C01": C01, "K": K_BULK})
    s = 0.25
    model = MechanicsModel(grid_nodes((81, 2, 5), s, dilation=1.65), mat, threads=2, subcells=(1, 1, 2))
    assert model.volumetric
    conds = [fixed(lambda x: np.isclose(x[:, 0], 0.0), "root"),
             roller(lambda x: np.isclose(x[:, 1], 0.0) | np.isclose(x[:, 1], s), "y", "plane_strain")]
    P = E_MOD * BEAM_H ** 3 / 12.0 / BEAM_L ** 2
    res = model.solve(conds, [Traction(lambda x: np.isclose(x[:, 0], BEAM_L), (0.0, 0.0, -P / BEAM_H))],
                      options=NewtonOptions(load_steps=2, threads=2))
    assert res.converged, res.message
    psi = model.rk.shape_functions(np.array([[BEAM_L, 0.5 * s, 0.5 * BEAM_H]]), gradients=False).psi
    for k, u in zip((0.5, 1.0), res.states):
        d = psi @ u
        u_rk, v_rk = -d[0, 0] / BEAM_L, -d[0, 2] / BEAM_L
        u_fe, v_fe = fe[k]
        assert abs(v_rk / v_fe - 1.0) <= 0.02, (k, v_rk, v_fe)
        assert abs(u_rk / u_fe - 1.0) <= 0.03, (k, u_rk, u_fe)


# ----------------------------------------------------------------------------- active muscle, pressure
def test_isometric_active_block_reaction_is_unchanged_by_sub_cells_with_the_treatment():
    """The isometric active block (1 x 1 x 4 cm, both ends clamped, blemker_muscle, fibres along z,
    alpha = 1; K/mu = 951): the held-end reaction with sub-cells (1, 1, 2) and the treatment is
    within 0.1 % of one-point SCNI (issue 16). Measured here -0.008 %; on 5 x 5 x 17 nodes
    -0.010 % (without the treatment -0.08 %; sub-cells (2, 2, 2) with it -0.011 %)."""
    s = 1.0 / 3.0
    nodes = grid_nodes((4, 4, 13), s, dilation=1.5)
    n = nodes.n_nodes
    ends = [fixed(lambda x: np.isclose(x[:, 2], 0.0), "bottom"), fixed(lambda x: np.isclose(x[:, 2], 4.0), "top")]
    force = {}
    for sub in ((1, 1, 1), (1, 1, 2)):
        m = MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=np.ones(n),
                           subcells=sub, threads=2)
        assert m.volumetric == (sub != (1, 1, 1))
        res = m.solve(ends, options=NewtonOptions(load_steps=4, threads=2))
        assert res.converged, res.message
        force[sub] = res.reactions["top"][-1][2]
    assert force[(1, 1, 1)] > 1.0  # the fibres pull: a real force, N
    assert abs(force[(1, 1, 2)] / force[(1, 1, 1)] - 1.0) <= 1e-3


def test_volumetric_treatment_with_follower_pressure():
    """Sub-cells, the treatment and a follower pressure (non-symmetric tangent, UMFPACK): the total
    tangent matches finite differences and Newton converges quadratically."""
    from myoscale.mechanics.solver import Pressure

    m = _small()
    right = lambda x: np.isclose(x[:, 0], 1.5)  # noqa: E731
    m.problem([fixed(_left, name="left")], pressures=[Pressure(right, 3.0)])
    u = 0.04 * np.random.default_rng(5).uniform(-1, 1, (m.n_nodes, 3))
    worst, K = _fd_error(m, u)
    assert worst <= 1e-6 * np.abs(K).max()
    res = m.solve([fixed(_left, name="left")], pressures=[Pressure(right, 3.0)],
                  options=NewtonOptions(load_steps=2))
    assert res.converged, res.message
    assert "umfpack" in res.linear_backend and res.step_iterations.max() <= 6


# ----------------------------------------------------------------------------- thick cylinder stresses
CYL_A, CYL_B, CYL_P = 1.0, 2.0, 0.28  # mu = 1 N/cm^2


def _cylinder(K, n_r, n_t):
    """The follower-pressure thick cylinder of test_mechanics_pressure.py (quarter annulus, n_r x n_t
    polar-grid nodes in two z layers, Voronoi cells, d = 2) at K = K mu, one-point SCNI with
    volumetric_patches pairing neighbouring node rings (and the two z layers): the cells of a
    patch share one dilatation. Max over the wall of |sigma_rr - exact| / p of the cells, the
    smoothed nodal stress (walls imposed) and the plain smoothing (walls=False)."""
    from test_mechanics_pressure import incompressible_inner_radius, quarter_annulus, solve_pressurized_quarter
    from myoscale.meshfree import scattered_nodes, voronoi_cells

    h = (CYL_B - CYL_A) / (n_r - 1)
    x, dom = quarter_annulus(CYL_A, CYL_B, n_r, n_t, h)
    nodes = scattered_nodes(x, dilation=2.0)
    ir, it, _ = np.unravel_index(np.arange(x.shape[0]), (n_r, n_t, 2))
    model = MechanicsModel(nodes, make_material("mooney_rivlin", {"C10": 0.5, "C01": 0.0, "K": K}),
                           cells=voronoi_cells(nodes, dom), volumetric_patches=(ir // 2) * n_t + it)
    assert model.volumetric
    res = solve_pressurized_quarter(model, CYL_A, h, CYL_P)
    a = incompressible_inner_radius(CYL_P, CYL_A, CYL_B, 1.0)
    R = np.hypot(x[:, 0], x[:, 1])
    c = a * a - CYL_A ** 2
    r = np.sqrt(R * R + c)
    exact = -CYL_P + (np.log(R / CYL_A) - np.log(r / a) + 0.5 * c * (1 / a ** 2 - 1 / r ** 2))
    th = np.arctan2(x[:, 1], x[:, 0])
    nrm = np.stack([np.cos(th), np.sin(th), 0 * th], axis=1)
    err = lambda s: np.abs(np.einsum("ni,nij,nj->n", nrm, s, nrm) - exact).max() / CYL_P  # noqa: E731
    on_inner = np.isclose(R, CYL_A)
    uh = model.rk.shape_functions(x[on_inner], gradients=False).psi @ res.u
    ur = np.einsum("ij,ij->i", uh[:, :2], x[on_inner][:, :2]).mean()
    return {"u_r_error": ur / (a - CYL_A) - 1.0, "cell": err(model.cauchy_stress(res.u)),
            "nodal": err(res.nodal_stress()), "plain": err(res.nodal_stress(walls=False))}


@pytest.fixture(scope="module")
def cylinder_1e4():
    """8 x 13 nodes at K = 10^4 mu."""
    return _cylinder(1e4, 8, 13)


def test_thick_cylinder_patches_remove_the_ring_to_ring_pressure_oscillation(cylinder_1e4):
    """sigma_rr of the cells against the analytic incompressible solution, max over the wall / p.
    One-point SCNI (each cell its own dilatation): 411 % at K = 10^4 mu, 226 % at 10^3 mu (the cell
    J alternates from ring to ring; RK-smoothed nodal stress: 221 % / 126 %). Patches of two rings:
    6.1 % at both K (measured), the inner-radius displacement within 0.5 % (issue 5: 2 %). The
    smoothed nodal stress: 3.98 % with the wall traction imposed (the plain smoothing 9.95 %: its
    one-sided reach at the inner wall, deviatoric part +12 %, pressure -4 %; the interior rings
    within 3 %); at these 8 x 13 nodes the cells of the second ring near the inner corners are
    themselves 4.9 % off (deviatoric 3.3 %, pressure 1.6 %), which no recovery removes."""
    assert abs(cylinder_1e4["u_r_error"]) <= 0.02
    assert cylinder_1e4["cell"] <= 0.08
    assert cylinder_1e4["nodal"] <= 0.045
    assert cylinder_1e4["plain"] >= 2.0 * cylinder_1e4["nodal"]


@pytest.mark.parametrize("K", [1e3, 1e4], ids=["K1e3", "K1e4"])
def test_thick_cylinder_smoothed_radial_stress_within_2_percent_of_p(K):
    """Issue 16: smoothed sigma_rr within 2 % of p (max over the radius) at K = 10^3 mu and 10^4 mu,
    at 15 x 25 nodes (spacing halved). Measured 1.77 % at both K (the wall traction imposed; plain
    smoothing 3.61 %, cells 4.0 %). The error sits at the second node ring from the inner wall;
    with halved spacing the smoothed error goes 3.98 % -> 1.77 % (plain smoothing 9.95 % -> 3.61 %,
    cells 6.1 % -> 4.0 %)."""
    out = _cylinder(K, 15, 25)
    assert abs(out["u_r_error"]) <= 0.02
    assert out["nodal"] <= 0.02
