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
        # a compressible material without the treatment: no warning (K / mu = 1.4)
        assert MechanicsModel(nodes, "mooney_rivlin_beam", subcells=(1, 1, 2), volumetric=False).volumetric is False
    with pytest.warns(UserWarning, match=r"K/mu = 250 > 100.*volumetric=False"):
        MechanicsModel(nodes, stiff, subcells=(1, 1, 2), volumetric=False)
    nh = make_material("neo_hookean", {"mu": 1.0, "lambda": 1e3})
    with pytest.warns(UserWarning, match="mooney_rivlin"):  # auto cannot help: says which laws can
        assert MechanicsModel(nodes, nh, subcells=(1, 1, 2)).volumetric is False
    with pytest.raises(myoscale.InputError, match=r"volumetric.*neo_hookean.*blemker_muscle.*mooney_rivlin"):
        MechanicsModel(nodes, nh, subcells=(1, 1, 2), volumetric=True)


def test_stress_outputs_carry_the_coarse_cell_pressure():
    """cauchy_stress: the sub-cells' mean stress is U'(J of the node's cell), equal in the
    sub-cells of one node; nodal_stress averages them and smooths with the RK functions (a
    homogeneous state is reproduced exactly)."""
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
    sh = m.nodal_stress(xh)
    assert sh.shape == (m.n_nodes, 3, 3)
    np.testing.assert_allclose(sh, np.broadcast_to(m.cauchy_stress(xh)[0], sh.shape), rtol=1e-10, atol=1e-12)
