"""Load-step predictors and load-step control of the Newton driver (issue 15, round 7;
myoscale/mechanics/newton.hpp "Predictor" and "Load-step control")."""
import numpy as np
import pytest

import myoscale
from myoscale.mechanics.solver import HISTORY_COLUMNS, MechanicsModel, NewtonOptions, fixed, prescribed
from myoscale.meshfree import grid_nodes

COL = HISTORY_COLUMNS.index


def _block(n=4, spacing=0.2):
    nodes = grid_nodes((n,) * 3, spacing, dilation=1.5)
    N = nodes.n_nodes
    return MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0.0, 0.0, 1.0], (N, 1)), activation=np.ones(N))


def _isometric(top):
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"), fixed(lambda x: np.isclose(x[:, 2], top), "top")]


def _first_residuals(r):
    """|R| at iteration 0 of each attempt (the start the predictor chose)."""
    return r.history[r.history[:, COL("iteration")] == 0][:, COL("residual")]


@pytest.fixture(scope="module")
def ramp():
    m, conds = _block(), _isometric(0.6)
    tight = dict(load_steps=6, tol_R=1e-12, store_states=False, method="direct")
    return m, conds, tight, m.solve(conds, options=NewtonOptions(**tight))


def test_the_tangent_predictor_starts_every_load_step_nearer_the_solution(ramp):
    m, conds, tight, none = ramp
    tangent = m.solve(conds, options=NewtonOptions(predictor="tangent", **tight))
    assert none.converged and tangent.converged
    assert np.abs(tangent.u - none.u).max() <= 1e-8 * np.abs(none.u).max()
    # the Euler step along the path (K at u_k): its start's residual is second order in the load step
    ratio = _first_residuals(tangent) / _first_residuals(none)
    assert ratio.size == 6 and np.all(ratio < 2e-3), ratio
    # one factorization for the predictor (step 1: nothing factored yet); later steps reuse the last factor
    assert tangent.predictor_factorizations == 1
    assert int(tangent.step_iterations.sum()) < int(none.step_iterations.sum())
    # F_ref keeps |R(u_k; s)| (the unbalanced active force): the same exit test as without predictor
    last = [np.flatnonzero(r.history[:, COL("step")] == k)[-1] for r in (none, tangent) for k in range(1, 7)]
    assert np.allclose(tangent.history[last[6:], COL("f_ref")], none.history[last[:6], COL("f_ref")], rtol=1e-6)


def test_the_tangent_predictor_with_newton_krylov_uses_the_projected_factor(ramp):
    m, conds, tight, none = ramp
    kw = dict(tight, method="newton_krylov")
    nk = m.solve(conds, options=NewtonOptions(**kw))
    tangent = m.solve(conds, options=NewtonOptions(predictor="tangent", **kw))
    assert nk.converged and tangent.converged
    assert np.abs(tangent.u - none.u).max() <= 1e-8 * np.abs(none.u).max()
    ratio = _first_residuals(tangent) / _first_residuals(nk)
    # step 1 has no factor yet (no predictor); later steps GMRES on the last tangent with the K+ factor
    assert ratio[0] == 1.0 and np.all(ratio[1:] < 2e-3), ratio
    assert tangent.predictor_factorizations == 0


def test_adaptive_load_steps_equal_fixed_ones_where_no_step_is_slow(ramp):
    m, conds, tight, none = ramp
    r = m.solve(conds, options=NewtonOptions(load_step_control="adaptive", **tight))
    assert r.converged and np.array_equal(r.u, none.u)
    assert r.steps_taken == r.attempts == 6 and r.cutbacks == 0
    assert none.steps_taken == none.attempts == 6


def test_adaptive_load_steps_shrink_after_slow_steps_and_reach_the_same_state(ramp):
    m, conds, tight, none = ramp
    # every sub-step needs more than one iteration: each shrinks the next by half, never below
    # 2^-max_cutbacks of a load step; one state per load step is still returned
    r = m.solve(conds, options=NewtonOptions(load_step_control="adaptive", step_target_iterations=1, **tight))
    assert r.converged and r.cutbacks == 0
    assert r.step_loads.tolist() == none.step_loads.tolist()
    assert r.steps_taken > 6 and r.attempts == r.steps_taken
    assert np.abs(r.u - none.u).max() <= 1e-8 * np.abs(none.u).max()


def test_bad_input_for_the_load_step_options():
    with pytest.raises(myoscale.InputError, match="predictor"):
        NewtonOptions(predictor="euler")
    with pytest.raises(myoscale.InputError, match="load_step_control"):
        NewtonOptions(load_step_control="auto")
    with pytest.raises(myoscale.InputError, match="load_step_control"):
        NewtonOptions(load_step_control=1)
    with pytest.raises(myoscale.InputError, match="step_target_iterations"):
        NewtonOptions(step_target_iterations=0)
    with pytest.raises(myoscale.InputError, match="step_target_iterations"):
        NewtonOptions(step_target_iterations=2.5)
    m, conds = _block(2, 0.2), _isometric(0.2)  # the C++ check (newton.cpp validate) past the Python one
    o = NewtonOptions(load_steps=1)._core(0.2)
    o.load_step_control = "sometimes"
    with pytest.raises(myoscale.InputError, match="load_step_control"):
        m.problem(conds)[0].solve(o)


def test_the_new_load_step_path_reaches_the_direct_solves_equilibrium_on_the_descending_limb():
    # the 5^3 block stretched 50 % along its fibres (bench mechanics_scale "stretched"): the equilibria
    # from s = 0.7 on are saddles (newton.hpp); the tangent predictor with adaptive steps reaches the
    # state the fixed-step direct solve does, without a cut-back there (measured: 44 sub-steps,
    # 137 iterations against 10 and 62)
    m = _block(5, 0.1)
    conds = [fixed(lambda x: np.isclose(x[:, 2], 0.0), "base"),
             prescribed(lambda x: np.isclose(x[:, 2], 0.4), (0.0, 0.0, 0.2), "z", "top")]
    tight = dict(load_steps=10, tol_R=1e-12, store_states=False, method="direct")
    ref = m.solve(conds, options=NewtonOptions(**tight))
    new = m.solve(conds, options=NewtonOptions(predictor="tangent", load_step_control="adaptive", **tight))
    assert ref.converged and new.converged and new.cutbacks == 0
    assert new.steps_taken > 10 and new.attempts == new.steps_taken
    assert np.abs(new.u - ref.u).max() <= 1e-8 * np.abs(ref.u).max()
