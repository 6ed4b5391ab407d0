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


def test_the_secant_predictor_starts_load_steps_nearer_the_solution():
    # NewtonOptions.predictor (newton.hpp): the isometric active block, where the activation drives
    nodes = grid_nodes((4, 4, 4), 0.2, dilation=1.5)
    N = nodes.n_nodes
    m = MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0.0, 0.0, 1.0], (N, 1)), activation=np.ones(N))
    conds = [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], 0.6), "top")]
    tight = dict(load_steps=6, tol_R=1e-12, store_states=False)
    none = m.solve(conds, options=NewtonOptions(**tight))
    secant = m.solve(conds, options=NewtonOptions(predictor="secant", **tight))
    assert none.converged and secant.converged
    assert np.abs(secant.u - none.u).max() <= 1e-8 * np.abs(none.u).max()
    col = HISTORY_COLUMNS.index
    for r in (none, secant):
        r.r0 = r.history[r.history[:, col("iteration")] == 0]
    # step 1 has no second state to extrapolate from: the same start; later steps start nearer
    assert secant.r0[0, col("residual")] == none.r0[0, col("residual")]
    assert np.all(secant.r0[1:, col("residual")] < 0.5 * none.r0[1:, col("residual")])
    # F_ref keeps the unbalanced active force at the last converged state: at the converged iterate
    # of every step (the last record) the exit test is the same
    last = [np.flatnonzero(r.history[:, col("step")] == k)[-1] for r in (none, secant) for k in range(1, 7)]
    f_ref = none.history[last[:6], col("f_ref")], secant.history[last[6:], col("f_ref")]
    assert np.allclose(f_ref[1], f_ref[0], rtol=1e-6)
    with pytest.raises(myoscale.InputError, match="predictor"):
        NewtonOptions(predictor="linear")
