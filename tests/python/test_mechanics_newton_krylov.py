"""Mechanics part 4b (issue 15): the SPD Newton matrix (each cell's material tangent projected
onto its positive semidefinite part), Newton-Krylov preconditioned by its Cholesky factor,
modified Newton, and factor reuse (myoscale/mechanics/newton.hpp, newton_krylov.hpp,
assembly.hpp)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError
from myoscale.mechanics import MechanicsModel, NewtonOptions, Pressure, SequenceCheckpoint, fixed, prescribed, roller
from myoscale.mechanics.linear_solvers import SolverOptions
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


@pytest.mark.parametrize("method", ["newton_krylov"])  # modified: no SPD Newton matrix converges here (below)
def test_projected_methods_converge_to_the_exact_tangent_solution_on_the_descending_limb(stretched, method):
    model, exact = stretched
    r = model.solve(stretched_conditions(), options=NewtonOptions(load_steps=10, method=method, **TIGHT))
    assert r.converged, r.message
    assert r.method == method and r.linear_backend == "cholmod_supernodal_llt"
    assert close(r, exact)
    assert np.abs(r.reactions["top"][-1] - exact.reactions["top"][-1]).max() <= \
        1e-8 * np.abs(exact.reactions["top"][-1]).max()
    assert r.cutbacks == 0
    assert 1 <= r.refactorizations
    assert r.krylov_iterations >= r.step_iterations.sum()
    assert r.fallback_steps == 0


def test_no_spd_newton_matrix_converges_to_the_descending_limb_equilibrium(stretched, isometric):
    """Modified Newton u <- u - eta M^-1 R with an SPD M converges to an equilibrium only if the
    eigenvalues mu of M^-1 K are positive there (the iteration matrix is I - eta M^-1 K). M^-1 K
    has the inertia of K (Sylvester): on the descending limb K is indefinite at the solution (a
    saddle of the energy), so 1 - eta mu > 1 for every step length: no line search helps. Measured
    with M = K+: 8 negative mu, the smallest -8.86; on the isometric block all mu > 0."""
    import scipy.linalg as sl
    for (model, exact), diverges in ((stretched, True), (isometric, False)):
        _, K, _ = model.assemble(exact.u, 1.0)
        Kp, _ = model.projected_tangent(exact.u, 1.0)
        mu = sl.eigh(K.toarray(), Kp.toarray(), eigvals_only=True)
        assert mu[-1] <= 1.0 + 1e-9  # K+ >= K: the projection only adds stiffness
        if diverges:
            assert mu[0] < -1.0 and (mu < 0).sum() >= 1
            assert np.abs(1.0 - mu).max() > 1.0  # spectral radius of I - K+^-1 K (eta = 1)
        else:
            assert mu[0] > 0.0


def test_a_gmres_failure_falls_back_to_the_descent_direction(isometric):
    model, exact = isometric
    starved = SolverOptions(max_iterations=1)  # GMRES stops after one iteration, short of the forcing term
    r = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=10, method="newton_krylov",
                                                                   solver_options=starved, **TIGHT))
    assert r.converged, r.message
    assert r.fallback_steps >= 1
    assert close(r, exact)


def test_failed_fallbacks_are_reported_with_the_last_converged_state(stretched):
    model, exact = stretched
    starved = SolverOptions(max_iterations=1)
    r = model.solve(stretched_conditions(), options=NewtonOptions(load_steps=10, method="newton_krylov",
                                                                   solver_options=starved, max_cutbacks=1))
    assert not r.converged
    assert "GMRES" in r.message and "descent direction" in r.message and "last converged load factor" in r.message
    assert r.fallback_steps >= 1
    # the last converged state is returned (a converged sub-step after a cut-back counts)
    assert r.step_loads[-1] <= r.load < 1.0 and np.all(np.isfinite(r.u)) and np.abs(r.u).max() > 0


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


def isometric_sequence(levels, refactor_every):
    """The isometric block through uniform activation levels by newton_krylov (all states kept)."""
    m = block(activation=None)
    acts = np.stack([np.full(m.n_nodes, a) for a in levels])
    times = 0.3 * np.arange(1, len(levels) + 1)
    opts = NewtonOptions(load_steps=2, method="newton_krylov", sequence_refactor_every=refactor_every)
    full = m.sequence(isometric_conditions(), times, acts, options=opts, store="all")
    assert full.completed, full.message
    return m, times, acts, opts, full


def test_resumed_newton_krylov_sequence_equals_the_uninterrupted_one_bit_for_bit(tmp_path):
    # the factor is kept across output times and refreshed at even output indices; resume at 2
    levels = np.array([0.0, 0.1, 0.2, 0.3, 0.25])
    m, times, acts, opts, full = isometric_sequence(levels, 2)
    conds = isometric_conditions()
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


def test_a_sequence_reusing_its_factor_resumes_bit_for_bit_at_any_index(tmp_path):
    # no forced refactorization (sequence_refactor_every = 0, the default): the factor made at output 0
    # serves the later ones (the policy may refresh it); the checkpoint carries the state it was made
    # at, and the last two output states for the predictor
    levels = np.array([0.1, 0.15, 0.2, 0.25, 0.3])
    m, times, acts, opts, full = isometric_sequence(levels, NewtonOptions().sequence_refactor_every)
    assert opts.sequence_refactor_every == 0
    conds = isometric_conditions()
    assert full.refactorizations[0] >= 1 and full.refactorizations[1:].sum() < levels.size - 1  # reused
    assert full.checkpoint.factor_u is not None
    for stop_at in (1, 3):
        stop = m.sequence(conds, times, acts, options=opts, store="all",
                          progress=lambda done, total: done < stop_at)
        ck = SequenceCheckpoint.read(stop.checkpoint.save(tmp_path / f"ck{stop_at}.npz"))
        assert np.array_equal(ck.factor_u, stop.checkpoint.factor_u)
        rest = block(activation=None).sequence(conds, times, acts, options=opts, checkpoint=ck, store="all")
        assert rest.completed and rest.first == stop_at
        assert np.array_equal(rest.states, full.states[stop_at:])
        assert np.array_equal(rest.reactions["top"], full.reactions["top"][stop_at:])
        assert np.array_equal(rest.krylov_iterations, full.krylov_iterations[stop_at:])
        assert np.array_equal(rest.refactorizations, full.refactorizations[stop_at:])


# refactor_excess of the two tests below: with the default 1 the rule does not fire on this small block
# (its factor's estimated cost, mostly K+'s assembly at this size, exceeds the ~15 excess GMRES
# iterations the six outputs accumulate); 0.1 refreshes it twice
EAGER = 0.1


def excess_sequence(excess):
    """The isometric block through a rising activation by newton_krylov, the factor made at output 0
    kept (no forced refactorization) and refreshed by the excess-iteration rule at `excess`."""
    levels = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    m = block(activation=None)
    acts = np.stack([np.full(m.n_nodes, a) for a in levels])
    times = 0.3 * np.arange(1, levels.size + 1)
    opts = NewtonOptions(load_steps=2, method="newton_krylov", refactor_excess=excess)
    full = m.sequence(isometric_conditions(), times, acts, options=opts, store="all")
    assert full.completed, full.message
    return m, times, acts, opts, full


def test_the_excess_rule_refreshes_a_factor_whose_gmres_work_pays_for_a_factorization():
    _, _, _, _, off = excess_sequence(0.0)   # the 30-iteration threshold alone
    _, _, _, _, eager = excess_sequence(EAGER)
    _, _, _, _, default = excess_sequence(NewtonOptions().refactor_excess)
    assert off.refactorizations.sum() == 1  # the factor of output 0 serves every later output
    assert eager.refactorizations[1:].sum() >= 1
    assert eager.krylov_iterations[1:].sum() < off.krylov_iterations[1:].sum()
    scale = np.abs(off.states).max()
    assert np.abs(eager.states - off.states).max() <= 1e-6 * scale  # both converged to the tolerance
    assert eager.checkpoint.factor_rate > 0.0
    # the default multiple counts the excess (the checkpoint carries it) without reaching the cost here
    assert default.refactorizations.sum() == 1 and default.checkpoint.factor_excess > 0.0


def test_a_sequence_with_the_excess_rule_resumes_bit_for_bit(tmp_path):
    # the checkpoint carries the factor's rate and excess count, so the resumed run refreshes the factor
    # where the uninterrupted one does
    m, times, acts, opts, full = excess_sequence(EAGER)
    conds = isometric_conditions()
    for stop_at in (2, 4):
        stop = m.sequence(conds, times, acts, options=opts, store="all", progress=lambda done, total: done < stop_at)
        ck = SequenceCheckpoint.read(stop.checkpoint.save(tmp_path / f"ck{stop_at}.npz"))
        assert ck.factor_rate == stop.checkpoint.factor_rate > 0.0
        assert ck.factor_excess == stop.checkpoint.factor_excess
        rest = block(activation=None).sequence(conds, times, acts, options=opts, checkpoint=ck, store="all")
        assert rest.completed and rest.first == stop_at
        assert np.array_equal(rest.states, full.states[stop_at:])
        assert np.array_equal(rest.krylov_iterations, full.krylov_iterations[stop_at:])
        assert np.array_equal(rest.refactorizations, full.refactorizations[stop_at:])


def test_projected_methods_refuse_bad_options_and_a_follower_pressure():
    for kw, name in ((dict(method="lu"), "method"), (dict(refactor_contraction=1.0), "refactor_contraction"),
                     (dict(refactor_excess=-1.0), "refactor_excess"),
                     (dict(refactor_excess=float("inf")), "refactor_excess"),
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


def test_newton_option_defaults_are_the_cpp_structs():
    # declared once, in C++ (mechanics/newton.hpp): the Python dataclass reads the bound struct
    import dataclasses
    from myoscale import _core
    cpp = _core.NewtonOptions().as_dict()
    shared = [f for f in dataclasses.fields(NewtonOptions) if f.name in cpp]
    assert len(shared) >= 15
    for f in shared:
        if f.name == "threads":  # Python None = C++ 0 (all threads)
            assert f.default is None and cpp["threads"] == 0
        elif f.name != "solver_options":
            assert f.default == cpp[f.name], f.name


def rising_sequence(chunked, drop=("previous_u", "previous2_u")):
    """The isometric block, activation rising 5 % per output time; chunked: one output time per
    call, resumed from a checkpoint without the `drop` states (both: no extrapolated predictor;
    previous2_u alone: the linear predictor only)."""
    m = block(activation=None)
    levels = 0.2 * 1.05 ** np.arange(6)
    acts = np.stack([np.full(m.n_nodes, a) for a in levels])
    times = 0.3 * np.arange(1, levels.size + 1)
    opts = NewtonOptions(load_steps=2, method="newton_krylov")
    if not chunked:
        return m.sequence(isometric_conditions(), times, acts, options=opts, store="all")
    ck, states, iters, hist = None, [], [], []
    for k in range(levels.size):
        r = m.sequence(isometric_conditions(), times, acts, options=opts, store="all", checkpoint=ck,
                       progress=lambda done, total, _k=k: done < _k + 1)
        states.append(r.states)
        iters.append(r.iterations)
        hist.append(r.history)
        ck = r.checkpoint
        for name in drop:
            setattr(ck, name, None)
    return np.concatenate(states), np.concatenate(iters), np.concatenate(hist)


def test_the_sequence_predictor_extrapolates_the_last_two_states():
    full = rising_sequence(False)
    assert full.completed, full.message
    states, iters, hist = rising_sequence(True)
    scale = np.abs(states).max()
    assert np.abs(full.states - states).max() <= 1e-6 * scale  # both converged to the tolerance
    assert np.array_equal(full.states[:2], states[:2])  # no predictor before two output states exist
    # the extrapolated predictor's residual (iteration 0) is far below the last state's
    r0 = lambda h: h[h[:, 2] == 0, 3]  # HISTORY_COLUMNS: iteration, residual
    assert np.all(r0(full.history)[2:] < 0.2 * r0(hist)[2:])
    assert full.iterations[2:].sum() < iters[2:].sum()
    assert full.checkpoint.previous_u is not None
    assert np.array_equal(full.checkpoint.previous_u, full.states[-2])
    assert np.array_equal(full.checkpoint.previous2_u, full.states[-3])


def test_the_quadratic_predictor_starts_closer_than_the_linear_one():
    # from the fourth output time on the quadratic through the last three states is a candidate: on
    # the smoothly rising activation its start residual is below the linear extrapolation's
    full = rising_sequence(False)
    _, _, linear = rising_sequence(True, drop=("previous2_u",))
    r0 = lambda h: h[h[:, 2] == 0, 3]
    assert np.array_equal(r0(full.history)[:3], r0(linear)[:3])  # the same starts before three states exist
    assert np.all(r0(full.history)[3:] < 0.5 * r0(linear)[3:])


def test_a_checkpoint_with_a_second_previous_state_but_no_previous_one_is_refused():
    full = rising_sequence(False)
    ck = full.checkpoint
    ck.previous_u = None
    m = block(activation=None)
    levels = 0.2 * 1.05 ** np.arange(8)
    acts = np.stack([np.full(m.n_nodes, a) for a in levels])
    with pytest.raises(InputError, match="previous2_u"):
        m.sequence(isometric_conditions(), 0.3 * np.arange(1, 9), acts, options=NewtonOptions(load_steps=2,
                   method="newton_krylov"), checkpoint=ck)
    ck = rising_sequence(False).checkpoint
    ck.factor_excess = -1.0
    with pytest.raises(InputError, match="factor_excess"):
        m.sequence(isometric_conditions(), 0.3 * np.arange(1, 9), acts, options=NewtonOptions(load_steps=2,
                   method="newton_krylov"), checkpoint=ck)


# ------------------------------------------------ the Krylov -> direct rule (newton.hpp)
SLOW = 3  # direct_krylov_iterations of the tests below: fewer than the reused factor needs on this block


def contrast_block():
    """The 5^3 block with its two bottom node layers tendon (Table 3-2) under the active muscle: a
    stiffness contrast like the calf phantom's (tendon/aponeurosis/fat/muscle), at CI size."""
    nodes = grid_nodes((N_SIDE,) * 3, S, dilation=1.5)
    n = nodes.n_nodes
    labels = (nodes.nodes[:, 2] < 1.5 * S).astype(np.int64)
    return MechanicsModel(nodes, {0: "blemker_muscle", 1: "tendon"}, labels=labels,
                          fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=np.where(labels == 0, 1.0, 0.0))


@pytest.fixture(scope="module")
def contrast():
    model = contrast_block()
    exact = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=4, method="direct", **TIGHT))
    assert exact.converged, exact.message
    return model, exact


def test_slow_krylov_switches_to_the_exact_tangent(contrast):
    model, exact = contrast
    off = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=4, method="newton_krylov", **TIGHT))
    assert off.converged, off.message
    # the default limit is not reached here; the reused factor needs more than SLOW iterations
    assert off.direct_fallbacks == 0 and off.fallback_steps == 0
    assert off.krylov_iterations > SLOW * off.step_iterations.sum()
    r = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=4, method="newton_krylov",
                                                                   direct_krylov_iterations=SLOW, **TIGHT))
    assert r.converged, r.message
    # the first GMRES solve past SLOW iterations stops there (the reused factor), the factor is
    # refreshed, GMRES with the fresh one stops at SLOW too: that step and every later one of the
    # solve is an exact-tangent direct step (no more refactorizations, no more GMRES iterations)
    krylov_steps = int(r.step_iterations.sum()) - r.direct_fallbacks
    assert r.direct_fallbacks == r.fallback_steps >= 4 and 1 <= krylov_steps <= 2
    assert r.refactorizations == 2 and r.krylov_iterations <= SLOW * (krylov_steps + 2)  # + the stopped two
    # with the default limit the rule does not fire here: the same run as with the rule off
    same = model.solve(isometric_conditions(), options=NewtonOptions(
        load_steps=4, method="newton_krylov", direct_krylov_iterations=SolverOptions().max_iterations, **TIGHT))
    assert np.array_equal(same.u, off.u) and same.krylov_iterations == off.krylov_iterations
    assert close(r, exact)
    assert np.abs(r.reactions["top"][-1] - exact.reactions["top"][-1]).max() <= \
        1e-8 * np.abs(exact.reactions["top"][-1]).max()


def test_the_rule_is_off_from_the_gmres_iteration_limit_and_refuses_bad_thresholds(contrast):
    model, _ = contrast
    capped = SolverOptions(max_iterations=SLOW)  # the GMRES limit itself: the descent fallback applies
    r = model.solve(isometric_conditions(), options=NewtonOptions(load_steps=4, method="newton_krylov",
                                                                   direct_krylov_iterations=SLOW,
                                                                   solver_options=capped))
    assert r.direct_fallbacks == 0
    for bad in (0, -1, 1.5, "10", True):
        with pytest.raises(InputError, match="direct_krylov_iterations"):
            NewtonOptions(direct_krylov_iterations=bad)


def contrast_sequence(refactor_every, **kw):
    m = contrast_block()
    m.set_activation(None)
    muscle = m.labels == 0
    levels = np.array([0.2, 0.3, 0.4, 0.5, 0.55])
    acts = np.stack([np.where(muscle, a, 0.0) for a in levels])
    times = 0.3 * np.arange(1, levels.size + 1)
    opts = NewtonOptions(load_steps=2, method="newton_krylov", sequence_refactor_every=refactor_every,
                         direct_krylov_iterations=SLOW)
    return m, times, acts, opts, m.sequence(isometric_conditions(), times, acts, options=opts, store="all", **kw)


@pytest.mark.parametrize("refactor_every, stops", [(2, (2, 3)), (0, (1, 3))])
def test_a_sequence_under_the_rule_resumes_bit_for_bit(tmp_path, refactor_every, stops):
    # refactor_every 2: the forced refactorization at outputs 2 and 4 tries a fresh factor again
    # (resume at 2: both runs refactor there; at 3 and with 0: the checkpoint carries factor_direct)
    m, times, acts, opts, full = contrast_sequence(refactor_every)
    assert full.completed, full.message
    assert full.direct_fallbacks.shape == (times.size,)
    # the rule fires at output 0 and holds at output 1: no GMRES, no refactorization there
    assert full.direct_fallbacks[0] >= 1 and full.direct_fallbacks[1] >= 1
    assert full.krylov_iterations[1] == 0 and full.refactorizations[1] == 0
    if refactor_every:  # the forced refactorization at output 2 tries Krylov steps again (they serve there)
        assert full.refactorizations[2] >= 1 and full.krylov_iterations[2] > 0 and full.direct_fallbacks[2] == 0
    else:  # never refactored: exact-tangent steps to the end
        assert np.all(full.direct_fallbacks >= 1) and not full.refactorizations[1:].any()
        assert not full.krylov_iterations[1:].any() and full.checkpoint.factor_direct
    for stop_at in stops:
        stop = m.sequence(isometric_conditions(), times, acts, options=opts, store="all",
                          progress=lambda done, total: done < stop_at)
        ck = SequenceCheckpoint.read(stop.checkpoint.save(tmp_path / f"ck{stop_at}.npz"))
        assert ck.factor_direct == (refactor_every == 0 or stop_at == 2)  # the rule's state, carried
        rest = contrast_block().sequence(isometric_conditions(), times, acts, options=opts, checkpoint=ck,
                                         store="all")
        assert rest.completed and rest.first == stop_at
        assert np.array_equal(rest.states, full.states[stop_at:])
        assert np.array_equal(rest.reactions["top"], full.reactions["top"][stop_at:])
        for name in ("direct_fallbacks", "krylov_iterations", "refactorizations", "iterations"):
            assert np.array_equal(getattr(rest, name), getattr(full, name)[stop_at:]), name
