"""RK-Galerkin FitzHugh-Nagumo, 1D and 3D anisotropic (SPEC.md §1.5; §12 GAL-1 and 3D-1).

3D-1 in the suite is size-reduced: the box keeps its fibre-direction length
and spacing (0.3, 0.5, 0.3) cm but its cross-section is cut to 3 x 3 nodes
around the probe line (x in [2.7, 3.3], z in [2.1, 2.7] for c_par; y in
[6.5, 7.5], z in [2.1, 2.7] for c_perp). The standalone stimulus is a slab
over the whole cross-section and the boundaries are zero-flux, so the
solution is the plane front of the full box; what is lost is only the RK
approximation's boundary layer (its shape functions differ within two nodes
of a boundary), which the reduced box has everywhere. The full box is run by
examples/fhn_3d.py: on the full box it measured c_par = 8.130, c_perp = 2.490, ratio 3.26 and
IMEX error 0.82 %, the same to the digits shown as the reduced columns here (247 s vs ~15 s).
"""
import numpy as np
import pytest

import myoscale
from myoscale import StabilityError
from myoscale.excitation import fitzhugh_nagumo as fhn
from myoscale.excitation import monodomain as mono
from myoscale.signals import first_crossing

from _interrupt import check_interrupts


# ---------------------------------------------------------------- operators

def test_conductivity_is_rotated_into_the_fibre_frame():
    D = mono.conductivity_tensor([0.0, 1.0, 0.0])
    np.testing.assert_allclose(D, np.diag([0.1, 1.0, 0.1]), atol=1e-15)
    e1 = np.array([1.0, 2.0, 2.0]) / 3.0
    e2, e3 = mono.fibre_triad(e1)
    R = np.column_stack([e1, e2, e3])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(np.cross(e1, e2), e3, atol=1e-14)
    # e2 is built from the axis least aligned with e1 (x here): e2 is perpendicular to it as well
    assert abs(np.dot(np.cross(e1, [1.0, 0.0, 0.0]) / np.linalg.norm(np.cross(e1, [1, 0, 0])), e2)) == pytest.approx(1.0)
    D = mono.conductivity_tensor(e1, {"d11": 2.0, "d22": 0.3, "d33": 0.2})
    np.testing.assert_allclose(D @ e1, 2.0 * e1, atol=1e-14)
    np.testing.assert_allclose(D @ e2, 0.3 * e2, atol=1e-14)
    np.testing.assert_allclose(D @ e3, 0.2 * e3, atol=1e-14)


def test_mass_and_stiffness_are_consistent_with_linear_fields():
    """Σ_I M_L,I = volume; K 1 = 0; x^T K x = ∫ e_x·D e_x = D_xx · volume (linear reproduction), for a
    rotated fibre field."""
    e1 = np.array([1.0, 1.0, 0.5]) / 1.5
    m = mono.Monodomain.box((5, 4, 6), (0.3, 0.5, 0.3), fibres=e1, mass="consistent")
    vol = 1.2 * 1.5 * 1.5
    assert m.lumped_mass.sum() == pytest.approx(vol, rel=1e-12)
    assert m.mass().sum() == pytest.approx(vol, rel=1e-12)
    K = m.stiffness()
    assert abs(K - K.T).max() < 1e-12 * abs(K).max()
    assert np.abs(K @ np.ones(m.n_nodes)).max() < 1e-11 * abs(K).max()
    D = mono.conductivity_tensor(e1)
    x = m.nodes
    for i in range(3):
        for j in range(3):
            assert x[:, i] @ (K @ x[:, j]) == pytest.approx(D[i, j] * vol, rel=1e-9, abs=1e-12)


# ---------------------------------------------------------------- GAL-1

def _gal1(eps, mass="consistent", scheme="euler", dt=0.004):
    m = mono.Monodomain.box((41,), 0.5, mass=mass)
    return m, m.run("S1", t_end=18.0, dt=dt, scheme=scheme, zones=mono.box([0.0], [eps]),
                    stimulus_current=-1000.0, stimulus_duration=0.5, probes=[10.0, 15.0])


def _gal1_fd(eps):
    r = fhn.solve_cable("S1", length=20.0, dx=0.5, dt=0.004, t_end=18.0, scheme="ftcs",
                        stimulus_current=-1000.0 * eps / 0.25, stimulus_duration=0.5, probe_x=[10.0, 15.0])
    return [float(first_crossing(r.t, r.probe_v[:, j])) for j in range(2)]


def test_GAL_1_stability_bound_of_the_consistent_mass_is_0_0506():
    m = mono.Monodomain.box((41,), 0.5, mass="consistent")
    st = m.stability("S1")
    assert 2.0 / st.lambda_max == pytest.approx(0.0506, abs=5e-5)
    assert st.lambda_max * 0.25 == pytest.approx(9.89, abs=0.01)  # λ h²/c1
    lumped = mono.Monodomain.box((41,), 0.5).stability("S1")
    assert lumped.lambda_max * 0.25 == pytest.approx(2.87, abs=0.01)


@pytest.mark.parametrize("eps, galerkin, fd", [(0.25, (10.29, 16.44), (10.51, 16.72)),
                                               (0.05, (10.74, 16.89), (10.78, 17.00))])
def test_GAL_1_galerkin_arrivals_agree_with_fd_within_3_percent(eps, galerkin, fd):
    _, r = _gal1(eps)
    t_gal = [r.probe_arrival(j) for j in range(2)]
    t_fd = _gal1_fd(eps)
    np.testing.assert_allclose(t_gal, galerkin, atol=0.01)
    np.testing.assert_allclose(t_fd, fd, atol=0.01)
    np.testing.assert_allclose(t_gal, t_fd, rtol=0.03)


# ---------------------------------------------------------------- 3D-1 (reduced)

S_3D = (0.3, 0.5, 0.3)


def _column_along_y(fibres=(0.0, 1.0, 0.0), mass="lumped"):
    """x in [2.7, 3.3], y in [0, 14], z in [2.1, 2.7]: 3 x 29 x 3 nodes."""
    return mono.Monodomain.box((3, 29, 3), S_3D, origin=(2.7, 0.0, 2.1), fibres=fibres, mass=mass)


def _column_along_x(fibres=(0.0, 1.0, 0.0)):
    """x in [0, 6], y in [6.5, 7.5], z in [2.1, 2.7]: 21 x 3 x 3 nodes."""
    return mono.Monodomain.box((21, 3, 3), S_3D, origin=(0.0, 6.5, 2.1), fibres=fibres)


def _arrival_at(m, r, point):
    i = int(np.argmin(np.linalg.norm(m.nodes - np.asarray(point), axis=1)))
    assert np.linalg.norm(m.nodes[i] - point) < 1e-9
    return float(r.arrival[i])


@pytest.fixture(scope="module")
def along():
    m = _column_along_y()
    return m, m.run("S3", t_end=4.0, zones=mono.slab(1, 11.5, 12.5))


def test_3D_1_reduced_fires_and_c_parallel_is_8_15(along):
    m, r = along
    assert r.dt == 0.003 and r.stability.dt_bound > 0.003
    t8, t2 = _arrival_at(m, r, (3, 8, 2.4)), _arrival_at(m, r, (3, 2, 2.4))
    assert np.isfinite(t8) and np.isfinite(t2)  # fires, and reaches y = 2
    c_par = 6.0 / (t2 - t8)
    assert c_par == pytest.approx(8.15, rel=0.10)


def test_3D_1_reduced_c_perpendicular_and_ratio(along):
    m, r = along
    c_par = 6.0 / (_arrival_at(m, r, (3, 2, 2.4)) - _arrival_at(m, r, (3, 8, 2.4)))
    mx = _column_along_x()
    rx = mx.run("S3", t_end=4.0, zones=mono.slab(0, -1.0, 0.3))
    c_perp = 3.0 / (_arrival_at(mx, rx, (4.8, 7, 2.4)) - _arrival_at(mx, rx, (1.8, 7, 2.4)))
    assert c_perp == pytest.approx(2.48, rel=0.15)
    assert 2.8 <= c_par / c_perp <= 3.7


@pytest.mark.parametrize("t_int, fires", [(5.0, 8), (10.0, 4), (15.0, 3)])
def test_3D_1_reduced_trains_re_excite(t_int, fires):
    m = mono.Monodomain.box((3, 21, 3), S_3D, origin=(2.7, 4.0, 2.1), fibres=(0.0, 1.0, 0.0))
    times = np.arange(0.0, 40.0, t_int)
    r = m.run("S3", t_end=60.0, zones=mono.slab(1, 11.5, 12.5), event_times=times,
              event_zones=np.zeros(times.size, dtype=int), interpolate=True)
    i = int(np.argmin(np.linalg.norm(m.nodes - np.array([3.0, 6.0, 2.4]), axis=1)))
    assert r.crossings[i] == fires == times.size


def test_rotated_fibres_give_the_same_speeds_along_the_rotated_axes():
    """Fibres along x on a grid whose x and y axes (and spacings) are swapped: the arrival field is
    the same field with x and y exchanged (to round-off)."""
    a = mono.Monodomain.box((3, 13, 3), (0.3, 0.5, 0.3), fibres=(0.0, 1.0, 0.0))
    b = mono.Monodomain.box((13, 3, 3), (0.5, 0.3, 0.3), fibres=(1.0, 0.0, 0.0))
    ra = a.run("S3", t_end=1.5, zones=mono.slab(1, -1.0, 0.5))
    rb = b.run("S3", t_end=1.5, zones=mono.slab(0, -1.0, 0.5))
    # node (i, j, k) of a is node (j, i, k) of b
    ta = ra.arrival.reshape(3, 13, 3)
    tb = rb.arrival.reshape(13, 3, 3).transpose(1, 0, 2)
    assert np.isfinite(ta).sum() > 20
    np.testing.assert_allclose(ta, tb, rtol=1e-9, atol=1e-12)


def test_imex_reproduces_forward_euler_arrivals_within_1_percent(along):
    m, r = along
    ri = m.run("S3", t_end=4.0, zones=mono.slab(1, 11.5, 12.5), scheme="imex", dt=0.004)
    ok = np.isfinite(r.arrival) & (m.nodes[:, 1] <= 10.0)
    assert ok.sum() > 50
    np.testing.assert_allclose(ri.arrival[ok], r.arrival[ok], rtol=0.01)
    assert ri.cg_iterations > 0 and ri.n_steps == 1000 and r.n_steps == 1333
    # warm start from the extrapolation 2 d^n - d^{n-1}: 5.23 CG iterations per step (6.73 from d^n)
    assert ri.cg_iterations / ri.n_steps < 6.0


def test_vtk_output_round_trips_through_meshio(tmp_path):
    import meshio
    m = mono.Monodomain.box((3, 7, 3), S_3D, fibres=(0.0, 1.0, 0.0))
    r = m.run("S3", t_end=0.6, zones=mono.slab(1, -1.0, 0.5), snapshot_times=[0.3, 0.6])
    paths = mono.write_vtk(m, r, str(tmp_path), name="wave")
    mesh = meshio.read(paths["arrival"])
    np.testing.assert_allclose(mesh.points, m.nodes)
    np.testing.assert_array_equal(mesh.point_data["arrival"], r.arrival)
    assert (tmp_path / "wave.pvd").exists() and (tmp_path / "wave_00001.vtu").exists()
    np.testing.assert_allclose(meshio.read(tmp_path / "wave_00001.vtu").point_data["V"], r.snapshots_v[1])


def test_arrival_figure_draws_the_mid_plane():
    from myoscale.plots import monodomain as pm
    m = mono.Monodomain.box((3, 7, 3), S_3D, fibres=(0.0, 1.0, 0.0))
    fig = pm.arrival_slices(m, np.linspace(0.0, 1.0, m.n_nodes), axis=2, positions=[0.0, 0.3])
    assert len(fig.axes) == 3  # two slices and the colour bar


# ---------------------------------------------------------------- errors, threads, interrupts

def test_dt_above_the_bound_is_a_stability_error_naming_it():
    m = _column_along_y()
    bound = m.stability("S3").dt_bound
    with pytest.raises(StabilityError, match="bound"):
        m.run("S3", t_end=0.1, dt=1.01 * bound, zones=mono.slab(1, 11.5, 12.5))


def test_ball_zones_and_events_drive_the_model():
    m = mono.Monodomain.box((7, 13, 5), S_3D, fibres=(0.0, 1.0, 0.0))
    zones = mono.points([[0.9, 3.0, 0.6], [0.9, 5.0, 0.6]], radius=0.5)
    assert (m.zone_node_counts(zones) > 0).all()
    b = m.zone_loads(zones)
    assert b.shape == (2, m.n_nodes) and (b.sum(axis=1) > 0).all()
    r = m.run("S3", t_end=1.5, zones=zones, event_times=[0.0], event_zones=[1])
    near1 = np.linalg.norm(m.nodes - [0.9, 5.0, 0.6], axis=1) < 0.3
    near0 = np.linalg.norm(m.nodes - [0.9, 3.0, 0.6], axis=1) < 0.3
    assert np.isfinite(r.arrival[near1]).all()
    assert r.arrival[near0].min() > r.arrival[near1].max()  # zone 0 never fired: reached later by the wave


def test_threads_are_capped_and_give_identical_results():
    m1 = mono.Monodomain.box((3, 9, 3), S_3D, fibres=(0.0, 1.0, 0.0), threads=1)
    mb = mono.Monodomain.box((3, 9, 3), S_3D, fibres=(0.0, 1.0, 0.0), threads=10 ** 5)
    z = mono.slab(1, -1.0, 0.5)
    r1 = m1.run("S3", t_end=0.6, zones=z)
    rb = mb.run("S3", t_end=0.6, zones=z)
    np.testing.assert_array_equal(r1.v_final, rb.v_final)


def test_tiled_step_with_deferred_nodes_gives_identical_results_on_two_threads():
    """15 x 17 x 15 nodes = 3,136 cells = 4 tiles of the lumped step (1024 cells each): two threads
    take two tiles each and update the nodes whose cells reach into the other thread's tiles after
    both are done: the same numbers as one thread (one thread where the machine has one core)."""
    m = mono.Monodomain.box((15, 17, 15), S_3D, fibres=(0.0, 1.0, 0.0), threads=1)
    z = mono.slab(1, -1.0, 1.0)
    r1, r2 = (m.run("S3", t_end=0.3, zones=z, threads=t) for t in (1, 2))
    assert r1.steps_done == 100
    for name in ("d_final", "v_final", "w_final", "crossings"):
        np.testing.assert_array_equal(getattr(r1, name), getattr(r2, name))
    np.testing.assert_array_equal(r1.arrival, r2.arrival)
    assert np.isfinite(r1.arrival).sum() > 100  # nodes have fired: arrivals are compared


def test_memory_budget_refuses_a_huge_model():
    myoscale.set_memory_budget(1e6)
    try:
        with pytest.raises(myoscale.MemoryBudgetError, match="monodomain"):
            mono.Monodomain.box((10, 10, 10), S_3D, fibres=(0.0, 1.0, 0.0))
    finally:
        myoscale.set_memory_budget(None)


def test_ctrl_c_stops_a_run():
    out = check_interrupts("""
    from myoscale.excitation import monodomain as mono
    m = mono.Monodomain.box((3, 29, 3), (0.3, 0.5, 0.3), fibres=(0.0, 1.0, 0.0))
    m.run("S3", t_end=1e4, zones=mono.slab(1, 11.5, 12.5))
    """, start_delay=5.0, need_result=True)  # the imports take a few seconds on a loaded machine
    assert "INTERRUPTED" in out


def test_voxel_mask_block_fires_and_its_travel_times_match_the_box_grid():
    """A 3 x 21 x 3 block of muscle voxels inside background (myoscale.model.VoxelModel's node set,
    Monodomain.voxels: the voxel boxes are the cells) against the box grid on the same nodes (cells
    between the nodes). The voxel domain reaches half a voxel beyond the outer nodes, so the slab
    zone holds more charge there and the whole voxel wave runs ~0.06 ms earlier; the travel times
    from the layer y = 3 (away from the stimulus, up to y = 8, clear of the far end) agree within
    0.003 ms, a twentieth of the time the front takes per 0.5 cm layer (measured 0.0013 ms), and
    the front speed over y = 3..8 within 1 % (measured 0.07 %)."""
    from myoscale.model import VoxelModel
    labels = np.zeros((5, 23, 5), dtype=np.int64)
    labels[1:4, 1:22, 1:4] = 1
    vm = VoxelModel(labels, S_3D, {1: "muscle"})
    mv = mono.Monodomain.voxels(vm.nodes, vm.spacing, fibres=(0.0, 1.0, 0.0))
    mb = mono.Monodomain.box((3, 21, 3), S_3D, origin=vm.nodes.min(axis=0), fibres=(0.0, 1.0, 0.0))
    assert mv.n_nodes == mb.n_nodes == 189
    zone = mono.slab(1, -1.0, vm.nodes[:, 1].min() + 0.5)
    rv, rb = mv.run("S3", t_end=2.5, zones=zone), mb.run("S3", t_end=2.5, zones=zone)
    iv, ib = np.lexsort(mv.nodes.T[::-1]), np.lexsort(mb.nodes.T[::-1])  # the same nodes, matched
    np.testing.assert_allclose(mv.nodes[iv], mb.nodes[ib], atol=1e-12)
    tv, tb, y = rv.arrival[iv], rb.arrival[ib], mb.nodes[ib][:, 1]
    assert np.isfinite(tv).all() and np.isfinite(tb).all()  # the masked block fires everywhere
    ref = y == 3.0
    sel = (y > 3.0) & (y <= 8.0)
    travel_v, travel_b = tv[sel] - tv[ref].mean(), tb[sel] - tb[ref].mean()
    assert travel_b.min() > 0.05
    np.testing.assert_allclose(travel_v, travel_b, rtol=0.0, atol=0.003)
    far = y == 8.0
    c_v = 5.0 / (tv[far].mean() - tv[ref].mean())
    c_b = 5.0 / (tb[far].mean() - tb[ref].mean())
    assert c_v == pytest.approx(c_b, rel=0.01)


def test_lumped_step_on_grid_rows_matches_the_sparse_matrix_step():
    """The lumped step's run path (a grid row of >= 8 interior cells: d read in place, F summed per
    line of nodes) against the same step with scipy.sparse products (Ψ_q, Ψ_q^T, K), 20 steps
    from an excited slab: within round-off, on 1 and 2 threads (identical)."""
    from myoscale import _core
    from myoscale.meshfree import RKApproximation
    m = mono.Monodomain.box((4, 5, 14), S_3D, fibres=(0.0, 1.0, 0.0), threads=1)  # rows of 13 cells
    p = fhn.parameter_set("S3")
    vr, wr = fhn.rest_state(p)
    d0 = np.full(m.n_nodes, vr)
    d0[m.nodes[:, 2] < 1.0] = -2.0
    w0 = np.full(m.n_quadrature, wr)
    psi = RKApproximation(m.nodeset).shape_functions(m.quadrature_points, gradients=False).psi.tocsr()
    K, wq, ml, dt = m.stiffness(), m._sys.quadrature_weights, m.lumped_mass, 0.003
    d, w = d0.copy(), w0.copy()
    for _ in range(20):
        vq = psi @ d
        r = wq * (p.c2 * vq - p.c3 / 3.0 * vq ** 3 + p.c4 * w)
        w = w + dt * (-(vq - p.a + p.b * w) / p.c5)
        d = d + dt * (psi.T @ r - p.c1 * (K @ d)) / ml
    d1, w1 = _core.monodomain_euler_steps(m._sys, p, dt, 20, d0, w0, 1)
    d2, w2 = _core.monodomain_euler_steps(m._sys, p, dt, 20, d0, w0, 2)
    assert np.abs(d - d0).max() > 0.1  # the front has moved
    np.testing.assert_allclose(d1, d, rtol=0, atol=1e-12)
    np.testing.assert_allclose(w1, w, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(w1, w2)
