"""FHN on neural trees (SPEC.md §1.4) and NMJ events at the endings (§2.1):
TREE-1, NMJ-1 on tree endings, the junction bound, resampling, interrupts."""
import numpy as np
import pytest

import myoscale
from myoscale.excitation import cable_tree as ct
from myoscale.signals import detect_crossings

from _interrupt import check_interrupts


@pytest.fixture(scope="module")
def y_grid():
    return ct.resample(ct.y_tree(), 0.1)


@pytest.fixture(scope="module")
def y_run(y_grid):
    return ct.solve_tree(y_grid, "S1", t_end=40.0, probe_nodes=y_grid.endings)


def _nearest(grid, x, y):
    return int(np.argmin(np.hypot(grid.positions[:, 0] - x, grid.positions[:, 1] - y)))


def test_y_tree_grid_shares_the_junction(y_grid):
    assert len(y_grid) == 151  # 3 branches x 50 intervals at dx = 0.1, junction shared
    b = y_grid.branches
    np.testing.assert_allclose(b["length"], 5.0, rtol=1e-14)
    assert list(b["n_intervals"]) == [50, 50, 50]
    np.testing.assert_allclose(b["h"], 0.1, rtol=1e-14)
    assert y_grid.edges.shape == (150, 2)


def test_TREE_1_arrival_times(y_grid, y_run):
    a = y_run.arrival
    assert a[_nearest(y_grid, 2.5, 0.0)] == pytest.approx(2.64, rel=0.02)   # middle of the root branch
    assert a[_nearest(y_grid, 5.0, 0.0)] == pytest.approx(7.17, rel=0.02)   # junction
    e0, e1 = y_grid.endings
    assert a[e0] == pytest.approx(12.60, rel=0.02)                            # both daughter ends
    assert a[e0] == a[e1]
    assert np.all(np.isfinite(a))                                             # every node is reached


def test_TREE_1_silent_at_Is_minus_10(y_grid):
    r = ct.solve_tree(y_grid, "S1", stimulus_current=-10.0)
    assert np.all(np.isnan(r.arrival))
    assert r.nmj_time.size == 0
    assert np.all(r.v_final > 0.5)  # back near rest, never excited


def test_arrival_is_the_package_crossing_detector(y_grid, y_run):
    # The recorded V(t) at the endings gives the same first downward crossing of 0.
    t = y_run.probe_t
    for j, e in enumerate(y_grid.endings):
        first = detect_crossings(t, y_run.probe_v[:, j], level=0.0, direction="down")[0]
        assert first == y_run.arrival[e]


def test_NMJ_1_on_tree_endings_one_event_each_with_rearm(y_grid, y_run):
    # One action potential: one event at every ending, at its downward crossing of V_th = 0.
    assert sorted(y_run.nmj_ending.tolist()) == [0, 1]
    for k, e in enumerate(y_grid.endings):
        ev = y_run.events_at(k)
        assert ev.size == 1 and ev[0] == y_run.arrival[e]
        # The re-arm rule, recomputed from V(t) with the package detector: same events.
        ref = detect_crossings(y_run.probe_t, y_run.probe_v[:, k], level=0.0, direction="down", rearm_level=0.5)
        np.testing.assert_array_equal(ev, ref)


def _nmj_rule(t, v, th, re, tref):
    """§2.1 in plain Python: events at v[k-1] > th >= v[k]; after an event disarmed
    until v has been above re and tref has passed since the event."""
    events, armed, returned, last = [], True, True, -np.inf
    for k in range(1, len(t)):
        if not armed:
            returned = returned or v[k] > re
            armed = returned and t[k] - last >= tref
        if armed and v[k - 1] > th >= v[k]:
            events.append(t[k])
            armed, returned, last = False, False, t[k]
    return np.array(events)


@pytest.mark.parametrize("rearm, refractory, expected", [(0.5, 0.0, 4), (1.98, 0.0, 2), (0.5, 50.0, 2)])
def test_NMJ_1_train_rearm_level_and_refractory(y_grid, rearm, refractory, expected):
    # A sustained root stimulus Is = -20 fires a train (4 waves by t = 150); between
    # waves V at the endings returns to ~1.97-1.99. A re-arm level above that, or a
    # refractory time longer than the interval, suppresses events.
    r = ct.solve_tree(y_grid, "S1", t_end=150.0, stimulus_current=-20.0, stimulus_duration=150.0,
                      nmj_rearm=rearm, nmj_refractory=refractory, probe_nodes=y_grid.endings)
    for k in range(2):
        ev = r.events_at(k)
        assert ev.size == expected
        np.testing.assert_array_equal(ev, _nmj_rule(r.probe_t, r.probe_v[:, k], 0.0, rearm, refractory))


def test_junction_bound_matches_spec(y_grid):
    b = ct.stability_bound(y_grid, "S1")
    assert b["cable_dt"] == pytest.approx(2 / 403, rel=1e-12)
    assert b["junction_dt"] == pytest.approx(2 / 303, rel=1e-12)  # (1 + N_c) dt c1/(A dx) + 3 dt <= 2
    assert not b["junction"]
    small = ct.stability_bound(y_grid, "S1", junction_area=0.01)
    assert small["junction"] and small["dt"] == pytest.approx(2 / 3003, rel=1e-12)


def test_dt_above_junction_bound_raises_naming_it(y_grid):
    with pytest.raises(myoscale.StabilityError, match="junction bound"):
        ct.solve_tree(y_grid, "S1", junction_area=0.01)
    with pytest.raises(myoscale.StabilityError, match="cable bound"):
        ct.solve_tree(y_grid, "S1", dt=0.005)
    r = ct.solve_tree(y_grid, "S1", junction_area=0.01, dt=0.0015, t_end=0.5, allow_unstable=True)
    assert r.steps_done > 0


def test_per_branch_areas_weight_the_junction():
    # A thick daughter draws more current from the junction: with radius 3 (A_b = 9)
    # on one daughter the wave reaches its end later than the thin one's... or not at all.
    pts = ct.y_tree().points
    thick = ct.make_tree(pts, [[0, 1], [1, 2], [1, 3]], radius=[1.0, 3.0, 1.0])
    g = ct.resample(thick, 0.1)
    assert sorted(g.branches["area"].tolist()) == [1.0, 1.0, 9.0]
    b = ct.stability_bound(g, "S1")
    assert b["junction_dt"] == pytest.approx(2 / (11 / (0.1 * 0.1) + 3), rel=1e-12)
    r = ct.solve_tree(g, "S1", t_end=30.0, dt=0.0015)
    ref = ct.solve_tree(ct.resample(ct.y_tree(), 0.1), "S1", t_end=30.0, dt=0.0015)
    j = _nearest(g, 5.0, 0.0)
    assert not r.arrival[j] < ref.arrival[j]  # the heavier junction is loaded more


def test_resampling_non_multiple_lengths():
    pts = np.array([[0, 0, 0], [1.03, 0, 0], [1.03, 0.26, 0]])
    g = ct.resample(ct.make_tree(pts, [[0, 1], [1, 2]]), 0.1)
    # one branch through the pass-through node 1: L = 1.29 -> 13 intervals of 1.29/13
    assert list(g.branches["n_intervals"]) == [13]
    assert g.branches["h"][0] == pytest.approx(1.29 / 13)
    steps = np.linalg.norm(np.diff(g.positions[[0, *range(2, 14), 1]], axis=0), axis=1)
    assert np.all(steps <= 1.29 / 13 + 1e-12)


def test_progress_can_stop_and_result_is_partial(y_grid):
    calls = []
    r = ct.solve_tree(y_grid, "S1", progress=lambda done, total: calls.append(done) or done < 512)
    assert r.steps_done == 512 and calls[-1] == 512


def test_interrupt_returns_partial_result():
    check_interrupts("""
    from myoscale.excitation import cable_tree as ct
    g = ct.resample(ct.y_tree(length=50.0), 0.1)
    ct.solve_tree(g, "S1", t_end=1e6)
    """, need_result=True)


def test_plots_draw_the_tree_and_the_endings(y_grid, y_run):
    from myoscale.plots import trees as pt

    for proj in ("3d", "xy"):
        fig = pt.tree_arrival_figure(y_run, projection=proj)
        assert len(fig.axes) == 2  # the tree and the colour bar
    fig = pt.ending_potentials_figure(y_run)
    lines = fig.axes[0].get_lines()
    assert len(lines) == 2 * 2 + 1  # V(t) and event markers per ending, the threshold line
    np.testing.assert_array_equal(lines[1].get_xdata(), y_run.events_at(0))


def test_write_vtk_polylines_with_arrival_times(tmp_path, y_grid, y_run):
    import meshio

    path = ct.write_vtk(tmp_path / "tree.vtu", y_grid, y_run)
    mesh = meshio.read(path)
    np.testing.assert_allclose(mesh.points, y_grid.positions)
    np.testing.assert_array_equal(mesh.cells_dict["line"], y_grid.edges)
    np.testing.assert_array_equal(mesh.point_data["arrival"], y_run.arrival)
    with pytest.raises(myoscale.InputError, match="result"):
        ct.write_vtk(tmp_path / "x.vtu", ct.resample(ct.y_tree(), 0.05), y_run)  # result of another grid
