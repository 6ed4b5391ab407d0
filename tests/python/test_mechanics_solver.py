"""Nonlinear RKPM/SCNI solver (SPEC.md §8): NL-1, NL-2, the Newton failure path and bad input."""
import numpy as np
import pytest

import myoscale
from myoscale.mechanics import make_material
from myoscale.mechanics.solver import (HISTORY_COLUMNS, MechanicsModel, NewtonOptions, Traction, fixed, prescribed,
                                       roller)
from myoscale.meshfree.rk import grid_nodes


def on(axis, value):
    return lambda x: np.isclose(x[:, axis], value, atol=1e-9)


# --------------------------------------------------------------------------- NL-1
NL1_LAMBDA = np.array([1.25, 1.5, 2.0, 2.5, 3.0])
NL1_NOMINAL_INCOMPRESSIBLE = np.array([0.53292, 0.81173, 1.16039, 1.90642, 4.09262])
NL1_NOMINAL_COMPRESSIBLE = np.array([0.53261, 0.81131, 1.15947, 1.90112, 4.05439])
NL1_LAMBDA_Z = np.array([0.80025, 0.66702, 0.50046, 0.40072, 0.33481])


def homogeneous_plane_strain(material, lam):
    """P11 and lambda_z of F = diag(lam, 1, lam_z) with P33 = 0 (scalar Newton on lam_z)."""
    lz = 1.0 / lam
    for _ in range(50):
        F = np.diag([lam, 1.0, lz])
        r = material.evaluate(F)
        dP = r.A[2, 2, 2, 2]
        step = r.P[2, 2] / dP
        lz -= step
        if abs(step) < 1e-14:
            break
    return material.evaluate(np.diag([lam, 1.0, lz]), tangent=False).P[0, 0], lz


@pytest.fixture(scope="module")
def nl1():
    nodes = grid_nodes((9, 3, 3), 0.5, dilation=1.5)
    model = MechanicsModel(nodes, "rubber_5_3")
    bcs = [roller(on(0, 0.0), "x", "x0"), roller(on(1, 0.0), "y", "y0"), roller(on(1, 1.0), "y", "y1"),
           roller(on(2, 0.0), "z", "z0"), prescribed(on(0, 4.0), [8.0, 0, 0], "x", "x4")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=16))
    return model, res


def test_NL_1_plane_strain_uniaxial_tension_matches_table(nl1):
    model, res = nl1
    assert res.converged, res.message
    assert res.step_loads.shape == (16,)
    lam = 1.0 + 2.0 * res.step_loads
    P11 = res.reactions["x4"][:, 0] / 1.0
    idx = [int(np.argmin(abs(lam - lt))) for lt in NL1_LAMBDA]
    assert np.allclose(lam[idx], NL1_LAMBDA)
    rel_c = np.abs(P11[idx] / NL1_NOMINAL_COMPRESSIBLE - 1)
    rel_i = np.abs(P11[idx] / NL1_NOMINAL_INCOMPRESSIBLE - 1)
    assert rel_c.max() <= 0.01, (P11[idx], rel_c)
    assert rel_i.max() <= 0.02, (P11[idx], rel_i)
    # lambda_z of the interior cells against the table (information: same tolerance)
    Fz = np.array([res.deformation_gradients(k)[:, 2, 2].mean() for k in idx])
    assert np.abs(Fz / NL1_LAMBDA_Z - 1).max() <= 0.01


def test_NL_1_every_load_step_matches_homogeneous_compressible_solution(nl1):
    model, res = nl1
    mat = make_material("rubber_5_3")
    lam = 1.0 + 2.0 * res.step_loads
    ref = np.array([homogeneous_plane_strain(mat, l)[0] for l in lam])
    P11 = res.reactions["x4"][:, 0]
    assert np.abs(P11 / ref - 1).max() <= 0.01, np.abs(P11 / ref - 1)
    # the homogeneous solution itself reproduces SPEC's compressible column
    tab = np.array([homogeneous_plane_strain(mat, l)[0] for l in NL1_LAMBDA])
    assert np.abs(tab / NL1_NOMINAL_COMPRESSIBLE - 1).max() <= 1e-4


# --------------------------------------------------------------------------- NL-2
NL2_GAMMA = np.array([0.5, 1.0, 1.5, 2.0])
NL2_SXZ = np.array([0.35844, 0.65200, 0.92831, 1.46000])
NL2_DIFF = np.array([0.17922, 0.65200, 1.39247, 2.92000])


def test_NL_2_simple_shear_interior_cauchy_stress_matches_table():
    nodes = grid_nodes((9, 3, 3), 0.125, dilation=1.5)
    model = MechanicsModel(nodes, "rubber_5_3")
    gmax = 2.0
    shear = lambda x: np.stack([gmax * x[:, 2], 0 * x[:, 2], 0 * x[:, 2]], axis=1)
    bcs = [fixed(on(2, 0.0), "z0"), prescribed(on(2, 0.25), [0.25 * gmax, 0, 0], "xyz", "z1"),
           prescribed(on(0, 0.0), shear, "xyz", "x0"), prescribed(on(0, 1.0), shear, "xyz", "x1"),
           roller(on(1, 0.0), "y", "y0"), roller(on(1, 0.25), "y", "y1")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=16))
    assert res.converged, res.message
    gamma = gmax * res.step_loads
    ijk = np.array(np.unravel_index(np.arange(model.n_nodes), (9, 3, 3))).T
    interior = (ijk[:, 0] >= 1) & (ijk[:, 0] <= 7) & (ijk[:, 1] == 1) & (ijk[:, 2] == 1)
    assert interior.sum() == 7
    V = model.cells.volumes[interior]
    for g, sxz_ref, diff_ref in zip(NL2_GAMMA, NL2_SXZ, NL2_DIFF):
        k = int(np.argmin(abs(gamma - g)))
        assert gamma[k] == pytest.approx(g)
        s = res.cauchy_stress(k)[interior]
        sbar = (V[:, None, None] * s).sum(0) / V.sum()
        assert sbar[0, 2] == pytest.approx(sxz_ref, rel=0.01)
        assert sbar[0, 0] - sbar[2, 2] == pytest.approx(diff_ref, rel=0.01)


# --------------------------------------------------------------------------- failure paths and bad input
def small_model(**kw):
    return MechanicsModel(grid_nodes((4, 3, 3), 0.5, dilation=1.5), "rubber_5_3", **kw)


def test_newton_failure_keeps_last_converged_state_and_history():
    model = small_model()
    bcs = [fixed(on(0, 0.0), "left"), prescribed(on(0, 1.5), [-1.6, 0, 0], "x", "right")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=2, max_cutbacks=2))
    assert not res.converged
    assert "Newton failed" in res.message and "inverted configuration" in res.message
    assert res.load < 1.0
    assert res.history.shape[1] == len(HISTORY_COLUMNS) and res.history.shape[0] > 0
    assert np.all(np.isfinite(res.u))
    assert res.states.shape[0] == res.step_loads.shape[0]


def test_traction_dead_load_reaction_balances():
    model = small_model()
    bcs = [fixed(on(0, 0.0), "left")]
    res = model.solve(bcs, tractions=[Traction(on(0, 1.5), [0.2, 0, 0])], options=NewtonOptions(load_steps=2))
    assert res.converged, res.message
    # the reaction on the fixed face balances the applied total force 0.2 * area 1.0
    assert res.reactions["left"][-1, 0] == pytest.approx(-0.2, rel=1e-6)
    assert res.u[:, 0].max() > 0


def test_free_rigid_body_mode_is_reported_before_factorizing():
    model = small_model()
    with pytest.raises(myoscale.SolverError, match="rigid-body modes free.*translation in y"):
        model.solve([roller(on(0, 0.0), "x")], options=NewtonOptions(load_steps=1))


def test_unknown_material_label_is_an_input_error():
    with pytest.raises(myoscale.InputError, match="no material assigned to label 3"):
        MechanicsModel(grid_nodes((4, 3, 3), 0.5), {0: "rubber_5_3"}, labels=np.r_[np.zeros(35, int), 3])


def test_bad_boundary_input():
    model = small_model()
    with pytest.raises(myoscale.InputError, match="selects no boundary node"):
        model.solve([fixed(on(0, 7.0))])
    with pytest.raises(myoscale.InputError, match="components"):
        prescribed(on(0, 0.0), [0, 0, 0], "xw")
    with pytest.raises(myoscale.InputError, match="no boundary conditions"):
        model.solve([])
    with pytest.raises(myoscale.InputError, match="load_steps"):
        NewtonOptions(load_steps=0)
    with pytest.raises(myoscale.InputError, match="3D"):
        MechanicsModel(grid_nodes((4, 3), 0.5), "rubber_5_3")


def test_default_penalty_follows_spec():
    model = small_model()
    m = make_material("rubber_5_3")
    mu, K = m.shear_modulus, m.bulk_modulus
    E = 9 * K * mu / (3 * K + mu)
    assert model.default_penalty() == pytest.approx(1e3 * E / 0.5)


def test_progress_reports_every_load_step_and_can_stop_the_run():
    model = small_model()
    bcs = [fixed(on(0, 0.0), "left"), prescribed(on(0, 1.5), [0.3, 0, 0], "x", "right")]
    seen = []
    res = model.solve(bcs, options=NewtonOptions(load_steps=4, progress=lambda d, t: seen.append((d, t))))
    assert res.converged and seen == [(1, 4), (2, 4), (3, 4), (4, 4)]
    res = model.solve(bcs, options=NewtonOptions(load_steps=4, progress=lambda d, t: d < 2))
    assert not res.converged and "stopped by the progress callback" in res.message
    assert res.load == pytest.approx(0.5) and res.states.shape[0] == 2


def test_reaction_equals_internal_force_on_the_face_and_R_vanishes_at_the_solution():
    model = small_model()
    bcs = [fixed(on(0, 0.0), "left"), prescribed(on(0, 1.5), [0.3, 0, 0], "x", "right")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=2))
    R, K, f_pen = model.assemble(res.u, 1.0)
    assert np.abs(R).max() <= 1e-8 * np.abs(f_pen).max() * 100
    # both reactions balance, and equal the summed penalty forces of their points
    assert res.reactions["left"][-1, 0] == pytest.approx(-res.reactions["right"][-1, 0], rel=1e-6)
    assert abs(f_pen.reshape(-1, 3)[:, 0].sum()) <= 1e-6 * abs(res.reactions["right"][-1, 0])
    assert (K - K.T).max() <= 1e-10 * abs(K).max()


def test_activation_ramps_with_the_load_and_contracts_an_active_muscle_block():
    nodes = grid_nodes((3, 3, 4), 0.5, dilation=1.5)
    n = nodes.n_nodes
    model = MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0, 0, 1.0], (n, 1)), activation=np.ones(n))
    bcs = [roller(on(2, 0.0), "z", "z0"), roller(on(0, 0.0), "x", "x0"), roller(on(1, 0.0), "y", "y0")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=4))
    assert res.converged, res.message
    top = res.u[np.isclose(nodes.nodes[:, 2], 1.5), 2]
    assert np.all(top < 0)  # the active fibres shorten the free block along N
    with pytest.raises(myoscale.InputError, match="needs fibres"):
        MechanicsModel(nodes, "blemker_muscle")
