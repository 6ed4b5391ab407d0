"""Backtracking line search in the Newton loop (issue 5; myoscale/mechanics/newton.hpp)."""
import numpy as np
import pytest

import myoscale
from myoscale.mechanics import make_material
from myoscale.mechanics.solver import HISTORY_COLUMNS, MechanicsModel, NewtonOptions, Traction, fixed, prescribed
from myoscale.meshfree import grid_nodes

STEP_FACTOR = HISTORY_COLUMNS.index("step_factor")


def _block():
    mat = make_material("mooney_rivlin", {"C10": 10.0, "C01": 10.0, "K": 400.0})
    return MechanicsModel(grid_nodes((4, 3, 3), 0.5, dilation=1.5), mat)


def _left(x):
    return np.isclose(x[:, 0], 0.0)


def _right(x):
    return np.isclose(x[:, 0], 1.5)


# Mooney-Rivlin C10 = C01 = 10, K = 400 (mu = 40, small-strain E ~ 116 N/cm^2): a dead
# compressive traction of T on the face x = 1.5 of the 1.5 cm block makes the first (linear)
# Newton step u_x ~ -1.5 T / 116, past the fixed face (det F < 0) for T > 116, while the
# nonlinear equilibrium exists (u_x ~ -0.66 at T = 130; 16 full-Newton load steps reach it).
T_CRUSH = 130.0


def test_line_search_converges_where_full_newton_steps_invert_the_body():
    m = _block()
    conds = [fixed(_left, name="left")]
    load = [Traction(_right, [-T_CRUSH, 0.0, 0.0])]
    plain = m.solve(conds, load, options=NewtonOptions(load_steps=1, max_cutbacks=0, line_search="off"))
    assert not plain.converged
    assert "inverted" in plain.message
    ls = m.solve(conds, load, options=NewtonOptions(load_steps=1, max_cutbacks=0))  # default: safeguard
    assert ls.converged, ls.message
    assert ls.cutbacks == 0
    eta = ls.history[:, STEP_FACTOR]
    assert eta.min() < 1.0 and eta[0] < 1.0  # the first step was shortened
    assert np.all(eta[ls.history[:, HISTORY_COLUMNS.index("increment")] > 0] > 0)
    # the same equilibrium as many small full-Newton load steps
    ref = m.solve(conds, load, options=NewtonOptions(load_steps=16, line_search="off"))
    assert ref.converged, ref.message
    assert np.abs(ls.u - ref.u).max() <= 1e-6 * np.abs(ref.u).max()
    # with cut-backs allowed, plain Newton needs them; the line search needs none
    plain_cut = m.solve(conds, load, options=NewtonOptions(load_steps=1, line_search="off"))
    assert plain_cut.converged and plain_cut.cutbacks >= 1
    assert ls.cutbacks < plain_cut.cutbacks
    assert ls.history.shape[0] < plain_cut.history.shape[0]  # fewer Newton iterations in all
    # the slope (Crisfield) criterion also gets there without cut-backs
    sl = m.solve(conds, load, options=NewtonOptions(load_steps=1, max_cutbacks=0, line_search="slope"))
    assert sl.converged and sl.cutbacks == 0
    assert np.abs(sl.u - ref.u).max() <= 1e-6 * np.abs(ref.u).max()


def test_line_search_keeps_full_steps_when_newton_converges():
    m = _block()
    conds = [fixed(_left, name="left"), prescribed(_right, [0.3, 0.0, 0.0], "x", name="right")]
    a = m.solve(conds, options=NewtonOptions(load_steps=4))
    b = m.solve(conds, options=NewtonOptions(load_steps=4, line_search="off"))
    assert a.converged and b.converged
    stepped = a.history[:, HISTORY_COLUMNS.index("increment")] > 0
    assert np.all(a.history[stepped, STEP_FACTOR] == 1.0)
    assert np.array_equal(a.step_iterations, b.step_iterations)
    assert np.abs(a.u - b.u).max() <= 1e-12 * np.abs(b.u).max()


def test_line_search_options_are_validated():
    with pytest.raises(myoscale.InputError, match="line_search_max"):
        NewtonOptions(line_search_max=-1)
    with pytest.raises(myoscale.InputError, match="line_search must be one of"):
        NewtonOptions(line_search="yes")
    with pytest.raises(myoscale.InputError, match="line_search must be one of"):
        NewtonOptions(line_search=True)
