"""Solver fallback paths (issue 5): an indefinite tangent that Newton still solves.

A fully activated muscle block (blemker_muscle, fibres along z) stretched 50 % along its
fibres: lambda* = 1.5 / lambda_ofl = 1.07 lies on the descending limb of the active
force-length curve (SPEC.md §6.3(d)), where the fibre stiffness is negative, so the
tangent at equilibrium has negative eigenvalues. CHOLMOD's LL^T then fails and "auto"
falls back (to UMFPACK's pivoting LU by default); CHOLMOD's LDL^T must give the same answer.
"""
import numpy as np
import myoscale
import pytest

from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed, prescribed
from myoscale.meshfree.rk import grid_nodes

N_SIDE, S = 5, 0.25
TOP = S * (N_SIDE - 1)


def _model():
    nodes = grid_nodes((N_SIDE,) * 3, S, dilation=1.5)
    n = nodes.n_nodes
    return MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=np.ones(n))


def _conditions():
    return [fixed(lambda x: np.isclose(x[:, 2], 0.0), "bottom"),
            prescribed(lambda x: np.isclose(x[:, 2], TOP), (0.0, 0.0, 0.5 * TOP), "z", "top")]


@pytest.fixture(scope="module")
def stretched():
    model = _model()
    result = model.solve(_conditions(), options=NewtonOptions(load_steps=10))
    return model, result


def test_indefinite_tangent_newton_converges_through_the_fallback(stretched):
    model, result = stretched
    assert result.converged, result.message
    assert result.linear_backend == "umfpack_lu"
    R, K, _ = model.assemble(result.u, 1.0)
    eig = np.linalg.eigvalsh(K.toarray())
    assert eig[0] < -1e-3 * abs(eig[-1]) / 1e3  # clearly negative, not round-off
    assert (eig < 0).sum() >= 1
    assert np.abs(R).max() <= 1e-6 * np.abs(result.reactions["top"][-1]).max()


def test_indefinite_tangent_fallback_matches_ldlt(stretched):
    _, result = stretched
    ldlt = _model().solve(_conditions(), options=NewtonOptions(load_steps=10, linear_solver="ldlt"))
    assert ldlt.converged and ldlt.linear_backend == "cholmod_simplicial_ldlt"
    assert np.abs(ldlt.u - result.u).max() <= 1e-8 * np.abs(result.u).max()


def test_cholesky_only_reports_the_indefinite_tangent_and_keeps_the_last_state():
    result = _model().solve(_conditions(), options=NewtonOptions(load_steps=10, linear_solver="cholmod",
                                                                max_cutbacks=1))
    assert not result.converged
    assert "not positive definite" in result.message
    # the active tangent is indefinite from the first step: the last converged state is the start
    assert result.step_loads.size == 0 and result.load == 0.0 and not result.u.any()
    assert result.history.shape[0] >= 2  # the first attempt and its cut-back are both recorded


def test_newton_passes_linear_solver_options(stretched):
    """NewtonOptions.solver_options reaches the C++ solver: the LDL^T-first chain of "auto"."""
    from myoscale.mechanics.linear_solvers import SolverOptions
    _, result = stretched
    r = _model().solve(_conditions(), options=NewtonOptions(
        load_steps=10, solver_options=SolverOptions(indefinite_fallback="ldlt")))
    assert r.converged and r.linear_backend == "cholmod_simplicial_ldlt"
    assert np.abs(r.u - result.u).max() <= 1e-8 * np.abs(result.u).max()
    with pytest.raises(myoscale.InputError, match="solver_options must be"):
        NewtonOptions(solver_options={"ordering": "amd"})
