"""Mechanics part 4b (issue 15): the SPD Newton matrix (each cell's material tangent projected
onto its positive semidefinite part), Newton-Krylov preconditioned by its Cholesky factor,
modified Newton, and factor reuse (myoscale/mechanics/newton.hpp, newton_krylov.hpp,
assembly.hpp)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError
from myoscale.mechanics import MechanicsModel, NewtonOptions, Pressure, SequenceCheckpoint, fixed, prescribed, roller
from myoscale.meshfree.rk import grid_nodes

N_SIDE, S = 5, 0.25
TOP = S * (N_SIDE - 1)
TIGHT = dict(tol_R=1e-12)


def at(axis, value):
    return lambda x: np.isclose(x[:, axis], value)


def block(activation=1.0, dilation=1.5, law="blemker_muscle"):
    nodes = grid_nodes((N_SIDE,) * 3, S, dilation=dilation)
    n = nodes.n_nodes
    act = None if activation is None else np.full(n, activation)
    return MechanicsModel(nodes, law, fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=act)


def stretched_conditions():
    """The descending-limb block of test_mechanics_fallbacks.py: stretched 50 % along the fibres."""
    return [fixed(at(2, 0.0), "bottom"), prescribed(at(2, TOP), (0.0, 0.0, 0.5 * TOP), "z", "top")]


def isometric_conditions():
    return [fixed(at(2, 0.0), "bottom"), fixed(at(2, TOP), "top")]


def close(a, b, rel=1e-8):
    return np.abs(a.u - b.u).max() <= rel * np.abs(b.u).max()


def exact_solution(conditions):
    """The active block and its exact-tangent direct solution (tol_R = 1e-12)."""
    model = block()
    exact = model.solve(conditions, options=NewtonOptions(load_steps=10, method="direct", **TIGHT))
    assert exact.converged, exact.message
    return model, exact


@pytest.fixture(scope="module")
def stretched():
    return exact_solution(stretched_conditions())


@pytest.fixture(scope="module")
def isometric():
    return exact_solution(isometric_conditions())


def test_projected_tangent_is_spd_where_the_exact_tangent_is_indefinite(stretched):
    model, exact = stretched
    _, K, _ = model.assemble(exact.u, 1.0)
    Kp, cells = model.projected_tangent(exact.u, 1.0)
    eig = np.linalg.eigvalsh(K.toarray())
    eig_p = np.linalg.eigvalsh(Kp.toarray())
    assert eig[0] < -1e-6 * eig[-1]  # the exact tangent is clearly indefinite on the descending limb
    assert 0.9 * model.n_nodes <= cells <= model.n_nodes  # nearly every cell: 117 of 125 measured
    assert eig_p[0] > 1e-9 * eig_p[-1]  # the projected one is positive definite
    assert np.abs(Kp - Kp.T).max() <= 1e-12 * np.abs(Kp).max()


def test_projected_tangent_equals_the_exact_tangent_where_the_material_tangent_is_psd():
    # neo-Hookean: its material tangent is PSD at u = 0 and under a small tension (blemker_muscle's
    # is too at u = 0, but a 2 % uniaxial stretch already gives it negative eigenvalues in every cell)
    model = block(activation=None, dilation=2.0, law="neo_hookean")
    model.solve(stretched_conditions()[:1], options=NewtonOptions(load_steps=1))  # builds the problem
    stretch = np.zeros((model.n_nodes, 3))
    stretch[:, 2] = 0.02 * model.nodeset.nodes[:, 2]  # 2 % along z
    for u in (np.zeros((model.n_nodes, 3)), stretch):
        _, K, _ = model.assemble(u, 1.0)
        Kp, cells = model.projected_tangent(u, 1.0)
        assert cells == 0
        assert np.array_equal(Kp.indptr, K.indptr) and np.array_equal(Kp.data, K.data)


@pytest.mark.parametrize("method", ["newton_krylov", pytest.param("modified", marks=pytest.mark.xfail(
    strict=True, reason="measured: modified Newton (K+ factor as the Newton matrix, refactored on poor "
    "contraction: 144 factorizations) fails at load 0.728 (step 8 of 10) after 5 cut-backs, the residual "
    "growing over 3 iterations; newton_krylov converges"))])
def test_projected_methods_converge_to_the_exact_tangent_solution_on_the_descending_limb(stretched, method):
    model, exact = stretched
    r = model.solve(stretched_conditions(), options=NewtonOptions(load_steps=10, method=method, **TIGHT))
    assert r.converged, r.message
    assert r.method == method and r.linear_backend == "cholmod_supernodal_llt"
    assert close(r, exact)
    assert np.abs(r.reactions["top"][-1] - exact.reactions["top"][-1]).max() <= \
        1e-8 * np.abs(exact.reactions["top"][-1]).max()
    assert 1 <= r.refactorizations
    if method == "newton_krylov":
        assert r.krylov_iterations >= r.step_iterations.sum()


@pytest.mark.parametrize("method", ["newton_krylov", "modified"])
def test_projected_methods_converge_to_the_exact_tangent_solution_on_the_isometric_block(isometric, method):
    model, exact = isometric
    r = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=10, method=method, **TIGHT))
    assert r.converged, r.message
    assert close(r, exact)
    # the factor is reused: fewer factorizations than Newton iterations
    assert 1 <= r.refactorizations < r.step_iterations.sum()


def test_a_stale_factor_triggers_a_refactorization(isometric):
    model, _ = isometric
    lazy = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=10, method="newton_krylov"))
    eager = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=10, method="newton_krylov",
                                                                       refactor_krylov_iterations=1))
    assert lazy.converged and eager.converged
    # with the threshold 1 every GMRES solve of more than one iteration marks the factor stale
    assert lazy.refactorizations < eager.refactorizations <= eager.step_iterations.sum()
    assert eager.krylov_iterations < lazy.krylov_iterations
    assert np.abs(eager.u - lazy.u).max() <= 1e-6 * np.abs(lazy.u).max()


def test_resumed_newton_krylov_sequence_equals_the_uninterrupted_one_bit_for_bit(tmp_path):
    m = block(activation=None)
    n = m.n_nodes
    # the factor is kept across output times and refreshed at even output indices; resume at 2
    opts = NewtonOptions(load_steps=2, method="newton_krylov", sequence_refactor_every=2)
    levels = np.array([0.0, 0.1, 0.2, 0.3, 0.25])
    times = 0.3 * np.arange(1, levels.size + 1)
    acts = np.stack([np.full(n, a) for a in levels])
    conds = isometric_conditions()
    full = m.sequence(conds, times, acts, options=opts, store="all")
    assert full.completed, full.message
    assert full.refactorizations.shape == (levels.size,)
    assert np.all(full.refactorizations[2::2] >= 1)  # forced at the refresh indices (0 converges at once)
    assert full.refactorizations.sum() < full.iterations.sum()  # and reused in between
    stop = m.sequence(conds, times, acts, options=opts, store="all", progress=lambda done, total: done < 2)
    ck = SequenceCheckpoint.read(stop.checkpoint.save(tmp_path / "ck.npz"))
    rest = block(activation=None).sequence(conds, times, acts, options=opts, checkpoint=ck, store="all")
    assert rest.completed and rest.first == 2
    assert np.array_equal(rest.states, full.states[2:])
    assert np.array_equal(rest.reactions["top"], full.reactions["top"][2:])
    assert np.array_equal(rest.refactorizations, full.refactorizations[2:])


def test_projected_methods_refuse_bad_options_and_a_follower_pressure():
    for kw, name in ((dict(method="lu"), "method"), (dict(refactor_contraction=1.0), "refactor_contraction"),
                     (dict(refactor_krylov_iterations=0), "refactor_krylov_iterations"),
                     (dict(max_iterations_modified=0), "max_iterations_modified"),
                     (dict(refactor_contraction=float("nan")), "refactor_contraction")):
        with pytest.raises(InputError, match=name):
            NewtonOptions(**kw)
    m = block(activation=None)
    with pytest.raises(InputError, match="symmetric"):
        m.solve(isometric_conditions()[:1], pressures=[Pressure(at(2, TOP), 1.0)],
                options=NewtonOptions(load_steps=1, method="newton_krylov"))


def test_free_rigid_modes_are_refused_before_any_factorization():
    m = block(activation=0.5)
    with pytest.raises(myoscale.SolverError, match="rigid"):
        m.solve([roller(at(2, 0.0), "z")], options=NewtonOptions(load_steps=1, method="modified"))


def test_a_factor_past_the_memory_budget_is_refused_from_the_symbolic_analysis():
    m = block(activation=0.5)
    conds = isometric_conditions()
    m.solve(conds, options=NewtonOptions(load_steps=1))  # builds everything at the normal budget
    try:
        myoscale.set_memory_budget(60_000)  # bytes: below the factor of this block (~ 1 MB)
        with pytest.raises(myoscale.MemoryBudgetError, match="predicted by the symbolic analysis") as e:
            m.solve(conds, options=NewtonOptions(load_steps=1, method="newton_krylov"))
        assert "memory budget" in str(e.value) and "krylov" in str(e.value)
        # "auto" reports the fallback to the Krylov backend instead
        r = m.solve(conds, options=NewtonOptions(load_steps=1))
        assert r.converged and r.linear_backend.startswith("krylov")
    finally:
        myoscale.set_memory_budget(None)
