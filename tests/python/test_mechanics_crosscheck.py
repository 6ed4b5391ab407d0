"""Cross-check of the RKPM/SCNI solver (SPEC.md §8) against scikit-fem (issue 5).

The problem (non-homogeneous, both codes solve it): a plane-strain block
2L x 2H with a centred 2a x 2b rectangular hole, pulled to 25 % nominal strain,
Mooney-Rivlin (SPEC.md §6.3(b)) with K = 100 mu, mu = 2 (C10 + C01). By symmetry
the quarter [0, L] x [0, H] minus [0, a) x [0, b) is modelled: rollers u_x = 0
on x = 0 and u_y = 0 on y = 0, u_x = 0.25 L prescribed on x = L (u_y free),
8 load steps.

* RK: grid nodes (spacing s = 1/16, one slab of two node layers in z with u_z = 0
  rollers on both z faces = plane strain) with the hole's interior nodes
  removed, SCNI cells = the voxel boxes clipped to the domain (voronoi_cells of
  the grid on the domain's conforming box decomposition), d = 1.5, penalty BCs.
* FE: the independent total-Lagrangian Newton of _skfem_reference (closed-form
  Mooney-Rivlin written in F, skfem LinearForm/BilinearForm assembly,
  biquadratic ElementQuad2, which does not lock at K = 100 mu), on a mesh
  graded towards the hole's re-entrant corner and on its uniform refinement.

Asserted: the FE reference changes by < 0.5 % from the graded mesh to its
refinement (reaction force and named-point displacements at full load), and
the RK agrees with the finer FE within 3 % on the same quantities at every load
step. Named points (full-model names): the midpoint of the hole edge normal to
the load (a, 0) (u_x), the loaded-end corner (L, H) (u_y), the midpoint of the
hole edge along the load (0, b) (u_y, next to the re-entrant corner, the most
mesh-sensitive) and the midpoint of the block's top edge (0, H) (u_y). Forces per unit thickness (the RK reaction divided by the slab
thickness s).
"""
import time

import numpy as np
import pytest

from _skfem_reference import PlaneStrainFE, block_with_hole_mesh, graded_coordinates, mooney_rivlin_pk1
from myoscale.mechanics import make_material
from myoscale.mechanics.solver import MechanicsModel, NewtonOptions, prescribed, roller
from myoscale.meshfree.rk import NodeSet, grid_nodes
from myoscale.meshfree.scni import PolytopeDomain, voronoi_cells

L, H, A_HOLE, B_HOLE = 1.5, 1.0, 0.5, 0.5  # cm (quarter model)
STRETCH = 0.25  # nominal strain of the pulled end
LOAD_STEPS = 8
C10, C01 = 0.5, 0.25  # N/cm^2
MU = 2.0 * (C10 + C01)
K_BULK = 100.0 * MU
RK_SPACING = 1.0 / 16.0
# named points (x, y) and the displacement component compared there
NAMED_POINTS = {"hole_edge_midpoint_ux": ((A_HOLE, 0.0), 0), "loaded_corner_uy": ((L, H), 1),
                "hole_top_midpoint_uy": ((0.0, B_HOLE), 1), "top_edge_midpoint_uy": ((0.0, H), 1)}
FE_COARSE_SPACING = 1 / 8  # graded mesh: this far from the hole corner, a quarter of it at the corner
FE_CONVERGENCE_TOL = 0.005
CROSSCHECK_TOL = 0.03


def fe_material(F):
    return mooney_rivlin_pk1(F, C10, C01, K_BULK, block=2)


def fe_solve(refine: bool):
    """FE on the graded mesh (h = 1/8 far away, 1/16, 1/32 at the corner (a, b)) or its refinement."""
    h = np.array([1, 1 / 2, 1 / 4, 1 / 2, 1]) * FE_COARSE_SPACING
    xs = graded_coordinates([0, 0.25, 0.375, 0.625, 0.75, L], h)
    ys = graded_coordinates([0, 0.25, 0.375, 0.625, 0.75, H], h)
    mesh = block_with_hole_mesh(xs, ys, (A_HOLE, B_HOLE))
    if refine:
        mesh = mesh.refined()
    fe = PlaneStrainFE(mesh, fe_material)
    fixed = {"x0": fe.dofs(lambda x: np.isclose(x[0], 0.0), 0), "y0": fe.dofs(lambda x: np.isclose(x[1], 0.0), 1)}
    pulled = fe.dofs(lambda x: np.isclose(x[0], L), 0)
    t0 = time.perf_counter()
    res = fe.solve(fixed, pulled, STRETCH * L, LOAD_STEPS, [p for p, _ in NAMED_POINTS.values()], tol=1e-9)
    res.seconds = time.perf_counter() - t0
    return res


def fe_quantities(res):
    """{name: (S,)}: reaction and the named displacement components at every load step."""
    out = {"reaction": res.reaction}
    for k, (name, (_, comp)) in enumerate(NAMED_POINTS.items()):
        out[name] = res.points[:, k, comp]
    return out


def rk_model():
    """Grid nodes minus the hole's interior, voxel-box SCNI cells clipped to the domain."""
    s = RK_SPACING
    grid = grid_nodes((int(round(L / s)) + 1, int(round(H / s)) + 1, 2), s, dilation=1.5)
    x = grid.nodes
    keep = ~((x[:, 0] < A_HOLE - 1e-9) & (x[:, 1] < B_HOLE - 1e-9))
    nodes = NodeSet(np.ascontiguousarray(x[keep]), np.ascontiguousarray(grid.support[keep]))
    # conforming box decomposition of the quarter block minus the hole (pieces meet face to face)
    domain = PolytopeDomain.union_of_boxes([((A_HOLE, 0, 0), (L, B_HOLE, s)), ((A_HOLE, B_HOLE, 0), (L, H, s)),
                                            ((0, B_HOLE, 0), (A_HOLE, H, s))])
    cells = voronoi_cells(nodes, domain)
    material = make_material("mooney_rivlin", {"C10": C10, "C01": C01, "K": K_BULK})
    return MechanicsModel(nodes, material, cells=cells, threads=1), domain


def rk_solve():
    t0 = time.perf_counter()
    model, domain = rk_model()
    s, tol = RK_SPACING, 1e-9
    bcs = [roller(lambda x: np.abs(x[:, 0]) < tol, "x", "x0"), roller(lambda x: np.abs(x[:, 1]) < tol, "y", "y0"),
           roller(lambda x: (np.abs(x[:, 2]) < tol) | (np.abs(x[:, 2] - s) < tol), "z", "z"),
           prescribed(lambda x: np.abs(x[:, 0] - L) < tol, [STRETCH * L, 0.0, 0.0], "x", "pull")]
    res = model.solve(bcs, options=NewtonOptions(load_steps=LOAD_STEPS, threads=1))
    pts = np.array([[p[0], p[1], 0.5 * s] for p, _ in NAMED_POINTS.values()])
    psi = model.rk.shape_functions(pts, gradients=False).psi
    q = {"reaction": res.reactions["pull"][:, 0] / s}
    for k, (name, (_, comp)) in enumerate(NAMED_POINTS.items()):
        q[name] = np.array([(psi @ res.states[i])[k, comp] for i in range(res.states.shape[0])])
    return model, domain, res, q, time.perf_counter() - t0


@pytest.fixture(scope="module")
def fe_pair():
    return fe_solve(refine=False), fe_solve(refine=True)


@pytest.fixture(scope="module")
def rk():
    return rk_solve()


def rel_diff(a, b):
    return np.abs(np.asarray(a) / np.asarray(b) - 1.0)


def test_closed_form_mooney_rivlin_matches_myoscale_material_and_differences(rng):
    """The FE's material is independent of myoscale's C++ one: both agree to 1e-8, and the
    closed form's A is the derivative of its P (central differences)."""
    F = np.eye(3) + 0.2 * rng.standard_normal((20, 3, 3))
    F[np.linalg.det(F) < 0, 0] *= -1.0
    P, A = mooney_rivlin_pk1(F, C10, C01, K_BULK)
    ref = make_material("mooney_rivlin", {"C10": C10, "C01": C01, "K": K_BULK}).evaluate(F)
    assert np.abs(P - ref.P).max() <= 1e-8 * np.abs(ref.P).max()
    assert np.abs(A - ref.A).max() <= 1e-8 * np.abs(ref.A).max()
    h = 1e-6
    Afd = np.zeros_like(A)
    for k in range(3):
        for l in range(3):
            E = np.zeros((3, 3))
            E[k, l] = h
            Afd[..., k, l] = (mooney_rivlin_pk1(F + E, C10, C01, K_BULK)[0]
                              - mooney_rivlin_pk1(F - E, C10, C01, K_BULK)[0]) / (2 * h)
    assert np.abs(A - Afd).max() <= 1e-6 * np.abs(A).max()
    _, A2 = mooney_rivlin_pk1(F, C10, C01, K_BULK, block=2)
    assert np.array_equal(A2, A[..., :2, :2, :2, :2])


def test_fe_reference_is_mesh_converged_within_half_a_percent(fe_pair):
    coarse, fine = fe_pair
    assert fine.n_dofs > 3 * coarse.n_dofs
    np.testing.assert_allclose(coarse.loads, np.arange(1, LOAD_STEPS + 1) / LOAD_STEPS)
    qc, qf = fe_quantities(coarse), fe_quantities(fine)
    for name in qc:  # at full load (early steps of the small hole-top displacement differ by <= 0.75 %)
        d = rel_diff(qc[name][-1], qf[name][-1])
        assert d < FE_CONVERGENCE_TOL, (name, qc[name][-1], qf[name][-1], d)
    # the reaction is a tension and grows with the load; the hole edge moves with the pull
    assert np.all(np.diff(qf["reaction"]) > 0) and qf["reaction"][0] > 0
    assert np.all(qf["hole_edge_midpoint_ux"] > 0) and np.all(qf["loaded_corner_uy"] < 0)


def test_mechanics_crosscheck_block_with_hole_matches_scikit_fem(fe_pair, rk):
    _, fine = fe_pair
    model, domain, res, q_rk, _ = rk
    assert res.converged, res.message
    # the RK model is the FE model's geometry: cell volumes sum to the slab's volume
    assert model.cells.volumes.sum() == pytest.approx(domain.volume, rel=1e-12)
    assert domain.volume == pytest.approx((L * H - A_HOLE * B_HOLE) * RK_SPACING, rel=1e-12)
    np.testing.assert_allclose(res.step_loads, fine.loads)
    q_fe = fe_quantities(fine)
    for name in q_fe:
        d = rel_diff(q_rk[name], q_fe[name])
        assert d.max() <= CROSSCHECK_TOL, (name, q_rk[name], q_fe[name], d)
