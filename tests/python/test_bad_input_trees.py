"""Bad input to every public callable of myoscale.excitation.cable_tree (SPEC
§1.4, §2.2): cycles, disconnected parts, non-positive areas, targets outside
the domain or coincident, a time step above the junction bound, and the usual
types/shapes/sizes -- a typed myoscale error whose message names the argument."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError, StabilityError
from myoscale.excitation import cable_tree as ct
from myoscale.plots import trees as pt

from _bad_input import Case, run_case

T = "myoscale.excitation.cable_tree."
SQ = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
PTS = np.random.default_rng(0).uniform(0, 5, (20, 3))
Y = ct.y_tree()
G = ct.resample(Y, 0.1)
P = "myoscale.plots.trees."
RUN = ct.solve_tree(G, t_end=1.0, probe_nodes=G.endings)
RUN_NOPROBE = ct.solve_tree(G, t_end=1.0)


def _budget(nbytes, call):
    myoscale.set_memory_budget(nbytes)
    try:
        call()
    finally:
        myoscale.set_memory_budget(None)


CASES = [
    # --- make_tree: the tree property and areas
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3], [3, 0]]), InputError, r"cycle.*node 0",
         "cycle"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 0]]), InputError, "cycle", "cycle, E = N - 1"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [2, 3]]), InputError, r"disconnected.*node 2",
         "disconnected"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], radius=[1, 0, 1]), InputError,
         r"radius.*node 2.*area", "zero area"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], radius=[1, 1, -2]), InputError,
         r"node 3", "negative area"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], radius=[1, 1]), InputError, "radius",
         "radius count"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 1], [2, 3]]), InputError, "node 1", "self loop"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 7], [2, 3]]), InputError, "segment", "bad index"),
    Case(T + "make_tree", lambda: ct.make_tree(np.vstack([SQ, SQ[3:]]), [[0, 1], [1, 2], [2, 3], [3, 4]]),
         InputError, r"zero length.*node 4", "zero-length segment"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ[:, :2], [[0, 1]]), InputError, "points", "2 columns"),
    Case(T + "make_tree", lambda: ct.make_tree(np.where(SQ == 1, np.nan, SQ), [[0, 1], [1, 2], [2, 3]]),
         InputError, "points", "nan"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0.5, 1]]), InputError, "segments", "float segments"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], root=9), InputError, "root"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], root="0"), InputError, "root", "string"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], served=[[0], [1]]), InputError,
         "served_indptr|ending", "served count"),
    Case(T + "make_tree", lambda: ct.make_tree(SQ, [[0, 1], [1, 2], [2, 3]], served="abc"), InputError, "served"),
    Case(T + "y_tree", lambda: ct.y_tree(length=-5), InputError, "length"),
    Case(T + "y_tree", lambda: ct.y_tree(angle=0.0), InputError, "angle"),
    # --- resample / served_points / stability_bound
    Case(T + "resample", lambda: ct.resample(Y, dx=0.0), InputError, "dx"),
    Case(T + "resample", lambda: ct.resample("tree", 0.1), InputError, "tree", "not a tree"),
    Case(T + "resample", lambda: _budget(1e4, lambda: ct.resample(ct.y_tree(length=1e4), 0.01)), MemoryBudgetError,
         "memory budget|budget", "huge grid"),
    Case(T + "served_points", lambda: ct.served_points(G), InputError, "tree", "grid instead"),
    Case(T + "area_matched", lambda: ct.area_matched(G), InputError, "tree", "grid instead"),
    Case(T + "stability_bound", lambda: ct.stability_bound(Y), InputError, "grid", "tree instead"),
    Case(T + "stability_bound", lambda: ct.stability_bound(G, junction_area=0.0), InputError, "junction_area"),
    Case(T + "stability_bound", lambda: ct.stability_bound(G, {"c3": -1.0}), InputError, r"fhn\.c3"),
    # --- solve_tree
    Case(T + "solve_tree", lambda: ct.solve_tree(G, junction_area=0.01), StabilityError, "junction bound",
         "dt above the junction bound"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, dt=0.0055), StabilityError, "cable bound", "dt above cable"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, dt=-1.0), InputError, "dt"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, t_end=np.inf), InputError, "t_end"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, t_end=1e30), InputError, "t_end", "step count"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_current=1e300), InputError, "stimulus_current"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_duration=-1.0), InputError, "stimulus_duration"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, nmj_rearm=-1.0), InputError, "rearm", "re-arm below V_th"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, nmj_refractory=-1.0), InputError, "nmj_refractory"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, probe_nodes=[1000]), InputError, "probe_nodes"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, probe_nodes=["a"]), InputError, "probe_nodes", "string probe"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, record_every=0), InputError, "record_every"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, interpolate="yes"), InputError, "interpolate"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, allow_unstable=1), InputError, "allow_unstable"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, progress="no"), InputError, "progress"),
    Case(T + "solve_tree", lambda: ct.solve_tree(Y), InputError, "grid", "tree instead of grid"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_onsets=[0.0, 5.0, 2.0]), InputError,
         "stimulus_onsets must be strictly increasing", "unsorted train"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_onsets=[-1.0]), InputError, r"stimulus_onsets\[0\]",
         "negative onset"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, t_end=1.0, stimulus_onsets=[0.0, 1.0]), InputError,
         r"stimulus_onsets\[1\] = 1 is not before t_end", "onset at t_end"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_onsets=[np.nan]), InputError, "stimulus_onsets",
         "nan onset"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_onsets="0 5"), InputError, "stimulus_onsets",
         "string train"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, stimulus_onsets=[[0.0]]), InputError, "stimulus_onsets",
         "2-D train"),
    Case(T + "solve_tree", lambda: ct.solve_tree(G, t_end=1e9, probe_nodes=[0]), MemoryBudgetError, "probes",
         "1e11 records"),
    # --- grow_tree: targets outside the domain or coincident, options
    Case(T + "grow_tree", lambda: ct.grow_tree(np.vstack([PTS, PTS[3:4]])), InputError, r"points 3 and 20 coincide",
         "coincident"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, domain=((0, 0, 0), (4, 5, 5))), InputError,
         r"point \d+ lies outside the domain", "outside domain"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, domain=((0, 0, 0), (5, 5))), InputError, "domain", "bad box"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, domain=((5, 5, 5), (0, 0, 0))), InputError, "domain", "reversed"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS[:1]), InputError, "n_end", "too few targets"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS[:, :2]), InputError, "targets", "2 columns"),
    Case(T + "grow_tree", lambda: ct.grow_tree(np.full((3, 3), np.nan)), InputError, "targets", "nan"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, seed=-1), InputError, "seed"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, seed=1.5), InputError, "seed", "float seed"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, segment_length=0.0), InputError, "segment_length"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, theta_max=0.0), InputError, "theta_max"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, theta_max=270.0), InputError, "theta_max"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, n_end=0), InputError, "n_end"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, direction=(0, 0, 0)), InputError, "direction"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, root=(0, 0)), InputError, "root"),
    Case(T + "grow_tree", lambda: ct.grow_tree(PTS, max_retries=-1), InputError, "max_retries"),
    Case(T + "grow_tree", lambda: _budget(1e3, lambda: ct.grow_tree(PTS)), MemoryBudgetError, "growth", "budget"),
    # --- write_vtk
    Case(T + "write_vtk", lambda: ct.write_vtk("x.vtu", Y), InputError, "grid", "tree instead"),
    Case(T + "write_vtk", lambda: ct.write_vtk("x.vtu", G, result=3), InputError, "result"),
    # --- plots.trees
    Case(P + "tree_arrival_figure", lambda: pt.tree_arrival_figure(G), InputError, "result", "grid instead"),
    Case(P + "tree_arrival_figure", lambda: pt.tree_arrival_figure(RUN, projection="xw"), InputError, "projection"),
    Case(P + "ending_potentials_figure", lambda: pt.ending_potentials_figure("run"), InputError, "result"),
    Case(P + "ending_potentials_figure", lambda: pt.ending_potentials_figure(RUN, endings=[5]), InputError,
         "endings", "out of range"),
    Case(P + "ending_potentials_figure", lambda: pt.ending_potentials_figure(RUN_NOPROBE), InputError,
         "probe_nodes", "nothing recorded"),
]

EXEMPT = {
    T + "NeuralTree": "bound result type built by make_tree / grow_tree (no Python constructor)",
    T + "TreeGrid": "bound result type built by resample (no Python constructor)",
    T + "TreeResult": "result container built by solve_tree",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)
