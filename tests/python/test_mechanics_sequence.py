"""Mechanics part 4a (issue 12): the problem as terms, state in and out, the activation as a
field, quasi-static sequences that resume bit for bit (myoscale/mechanics/problem.hpp,
newton.hpp, sequence.hpp)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError
from myoscale import meshfree as mf
from myoscale.mechanics import (MechanicsModel, NewtonOptions, SequenceCheckpoint, Spring, Traction, fixed,
                                roller)

from _interrupt import check_interrupts


def at(axis, value):
    return lambda x: np.isclose(x[:, axis], value)


SHAPE, S = (4, 3, 3), 0.5
LENGTH_Z = 1.0


def muscle(activation=None):
    nodes = mf.grid_nodes(SHAPE, S)
    n = nodes.n_nodes
    return MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0.0, 0.0, 1.0], (n, 1)), activation=activation)


def conditions():
    # held on z = 0, a dead load pulling z = 1 along the fibres: loads stay at full value in a sequence
    return [fixed(at(2, 0.0), "base")]


def tractions():
    return [Traction(at(2, LENGTH_Z), (0.0, 0.0, 0.5))]


OPTS = NewtonOptions(load_steps=2)
LEVELS = np.array([0.0, 0.05, 0.1, 0.15, 0.1, 0.03])
TIMES = 0.3 * np.arange(1, LEVELS.size + 1)  # ms


def field(level, n):
    return np.full(n, level)


def test_set_activation_without_rebuilding_equals_a_rebuilt_model():
    m = muscle()
    n = m.n_nodes
    alpha = np.linspace(0.0, 0.3, n)
    m.set_activation(alpha)
    a = m.solve(conditions(), tractions(), options=OPTS)
    b = muscle(alpha).solve(conditions(), tractions(), options=OPTS)
    assert a.converged and b.converged
    assert np.array_equal(a.u, b.u)
    assert np.array_equal(a.reactions["base"], b.reactions["base"])
    # and the stress a result reports uses the activation of its own solve
    m.set_activation(None)
    assert np.array_equal(a.cauchy_stress(), b.cauchy_stress())


def test_solve_takes_an_initial_state_and_returns_the_converged_one():
    m = muscle(field(0.1, 36))
    first = m.solve(conditions(), tractions(), options=OPTS)
    again = m.solve(conditions(), tractions(), options=NewtonOptions(load_steps=1), initial=first.u)
    assert again.converged
    assert np.max(np.abs(again.u - first.u)) <= 1e-8 * np.max(np.abs(first.u))
    # from the converged state Newton needs fewer iterations than from zero
    cold = m.solve(conditions(), tractions(), options=NewtonOptions(load_steps=1))
    assert again.step_iterations[0] < cold.step_iterations[0]


@pytest.fixture(scope="module")
def sequence_run():
    m = muscle()
    n = m.n_nodes
    start = m.solve(conditions(), tractions(), options=OPTS)  # the loads, no activation
    acts = np.stack([field(a, n) for a in LEVELS])
    seq = m.sequence(conditions(), TIMES, acts, tractions=tractions(), options=OPTS, initial=start.u, store="all")
    return m, start, acts, seq


def test_sequence_from_warm_starts_equals_independent_solves(sequence_run):
    m, start, acts, seq = sequence_run
    assert seq.completed, seq.message
    assert np.array_equal(seq.times, TIMES)
    assert seq.states.shape == (TIMES.size, m.n_nodes, 3)
    # the first output time has the start's activation (0): converged at the predictor
    assert seq.iterations[0] == 0 and np.all(seq.iterations[1:] >= 1) and np.all(seq.cutbacks >= 0)
    for k, a in enumerate(LEVELS):
        ref = muscle(field(a, m.n_nodes)).solve(conditions(), tractions(), options=OPTS)
        assert ref.converged
        scale = np.max(np.abs(ref.u))
        # both are converged to the Newton tolerance (tol_R 1e-8 of F_ref)
        assert np.max(np.abs(seq.states[k] - ref.u)) <= 1e-6 * scale, k
        assert np.allclose(seq.reactions["base"][k], ref.reactions["base"][-1], rtol=1e-6, atol=1e-9)
    # the activation shortens the block against the load: the top moves down, then back
    top = np.isclose(m.nodeset.nodes[:, 2], LENGTH_Z)
    uz = seq.states[:, top, 2].mean(axis=1)
    assert uz[3] < uz[1] < uz[0] and uz[5] > uz[3]


def test_sequence_warm_start_needs_fewer_iterations_than_independent_solves(sequence_run):
    m, start, acts, seq = sequence_run
    cold = [muscle(field(a, m.n_nodes)).solve(conditions(), tractions(), options=OPTS).step_iterations.sum()
            for a in LEVELS]
    assert seq.iterations.sum() < sum(cold)


def test_resumed_sequence_equals_the_uninterrupted_one_bit_for_bit(sequence_run, tmp_path):
    m, start, acts, seq = sequence_run
    stop = m.sequence(conditions(), TIMES, acts, tractions=tractions(), options=OPTS, initial=start.u, store="all",
                      progress=lambda done, total: done < 3)
    assert not stop.completed and stop.checkpoint.next == 3 and stop.times.size == 3
    path = stop.checkpoint.save(tmp_path / "ck.npz")
    ck = SequenceCheckpoint.read(path)
    fresh = muscle()  # a new model of the same problem: the checkpoint's fingerprint matches
    rest = fresh.sequence(conditions(), TIMES, acts, tractions=tractions(), options=OPTS, checkpoint=ck, store="all")
    assert rest.completed and rest.first == 3
    assert np.array_equal(rest.states, seq.states[3:])
    assert np.array_equal(rest.reactions["base"], seq.reactions["base"][3:])
    assert np.array_equal(rest.u, seq.u)


def test_in_run_checkpoints_resume_bit_for_bit_and_keep_the_factor(sequence_run, tmp_path):
    # issue 19 round 6: on_checkpoint every 2 output times (global indices 2, 4); the run goes on with
    # its factor of the projected tangent, so it equals the run without checkpoints, and a run resumed
    # from any of them equals both (the resumed run re-makes the factor at the checkpoint's state)
    m, start, acts, seq = sequence_run
    opts = NewtonOptions(load_steps=2, method="newton_krylov")
    kw = dict(tractions=tractions(), options=opts, initial=start.u, store="all")
    plain = m.sequence(conditions(), TIMES, acts, **kw)
    seen = []
    full = m.sequence(conditions(), TIMES, acts, checkpoint_every=2, on_checkpoint=lambda r: seen.append(r), **kw)
    assert plain.completed and full.completed
    assert [r.checkpoint.next for r in seen] == [2, 4] and [r.times.size for r in seen] == [2, 4]
    assert full.refactorizations.sum() == plain.refactorizations.sum() >= 1
    assert np.array_equal(full.states, plain.states) and np.array_equal(full.krylov_iterations, plain.krylov_iterations)
    for r in seen:
        k = r.checkpoint.next
        assert r.checkpoint.factor_u is not None and np.array_equal(r.states, full.states[:k])
        stop = m.sequence(conditions(), TIMES, acts, progress=lambda done, total, _k=k: done < _k, **kw)
        assert np.array_equal(stop.checkpoint.u, r.checkpoint.u)
        assert np.array_equal(stop.checkpoint.factor_u, r.checkpoint.factor_u)
        ck = SequenceCheckpoint.read(r.checkpoint.save(tmp_path / f"ck{k}.npz"))
        again = []
        rest = muscle().sequence(conditions(), TIMES, acts, tractions=tractions(), options=opts, checkpoint=ck,
                                 store="all", checkpoint_every=2,
                                 on_checkpoint=lambda x: again.append(x.checkpoint.next))
        assert rest.completed and rest.first == k and again == [n for n in (4,) if n > k]
        assert np.array_equal(rest.states, full.states[k:])
        assert np.array_equal(rest.reactions["base"], full.reactions["base"][k:])
        assert np.array_equal(rest.krylov_iterations, full.krylov_iterations[k:])
    # returning False stops there, with that checkpoint
    first = m.sequence(conditions(), TIMES, acts, checkpoint_every=3, on_checkpoint=lambda r: False, **kw)
    assert not first.completed and first.checkpoint.next == 3 and "checkpoint callback" in first.message
    with pytest.raises(InputError, match="checkpoint_every >= 1"):
        m.sequence(conditions(), TIMES, acts, on_checkpoint=lambda r: None, **kw)
    with pytest.raises(InputError, match="on_checkpoint must be a callable"):
        m.sequence(conditions(), TIMES, acts, checkpoint_every=2, on_checkpoint=3, **kw)
    with pytest.raises(InputError, match="checkpoint_every must be >= 0"):
        m.sequence(conditions(), TIMES, acts, checkpoint_every=-1, **kw)


def test_sequence_activation_may_be_a_callable_of_time(sequence_run):
    m, start, acts, seq = sequence_run
    lookup = dict(zip(TIMES.tolist(), LEVELS.tolist()))
    res = m.sequence(conditions(), TIMES, lambda t: np.full(m.n_nodes, lookup[t]), tractions=tractions(),
                     options=OPTS, initial=start.u, store="last")
    assert np.array_equal(res.u, seq.u) and res.states.shape == (1, m.n_nodes, 3)


def test_a_spring_term_holds_a_free_body_against_its_analytic_stiffness():
    """Springs k (N/cm) to ground at every node x_B and a point force c at each x_B (the nodal
    forces f_I = c sum_B Psi_I(x_B)): the exact solution is the rigid translation d = c / k
    (RK reproduces constants, so the translation has no strain and every spring carries c)."""
    nodes = mf.grid_nodes((3, 3, 3), S)
    m = MechanicsModel(nodes, "rubber_5_3")
    k, c = 40.0, 0.03
    psi = m.rk.shape_functions(nodes.nodes, gradients=False).psi
    f = np.zeros((m.n_nodes, 3))
    f[:, 0] = c * np.asarray(psi.T @ np.ones(m.n_nodes)).ravel()
    # a roller normal to z holds z (and the tilts); x and y are held by the springs alone
    res = m.solve([roller(at(2, 0.0), "z")], nodal_forces=f,
                  springs=[Spring(lambda x: np.ones(len(x), bool), k, "xy")], options=NewtonOptions(load_steps=1))
    assert res.converged
    assert np.allclose(res.u[:, 0], c / k, rtol=1e-9, atol=0)
    assert np.max(np.abs(res.u[:, 1:])) <= 1e-12


def test_sequence_bad_input_is_refused_with_clear_messages(sequence_run):
    m, start, acts, seq = sequence_run
    n = m.n_nodes
    run = lambda **kw: m.sequence(conditions(), **{"times": TIMES, "activation": acts, "tractions": tractions(),
                                                   "options": OPTS, **kw})
    with pytest.raises(InputError, match="must increase"):
        run(times=[0.3, 0.3, 0.9, 1.2, 1.5, 1.8])
    with pytest.raises(InputError, match=r"outside \[0, 1\]"):
        run(activation=np.full((TIMES.size, n), 1.5))
    with pytest.raises(InputError, match="activation"):
        run(activation=np.zeros((TIMES.size, n + 1)))
    with pytest.raises(InputError, match="activation"):
        run(activation=np.full((TIMES.size, n), np.nan))
    with pytest.raises(InputError, match="initial"):
        run(initial=np.zeros((n, 2)))
    with pytest.raises(InputError, match="initial"):
        run(initial=np.full((n, 3), np.inf))
    # a bad field from a callable mid-run: InputError carrying what was completed
    with pytest.raises(InputError, match=r"\[0, 1\]") as e:
        run(activation=lambda t: np.full(n, 0.1 if t < 1.0 else 2.0))
    assert e.value.result.times.size == 3 and e.value.result.checkpoint.next == 3
    # a checkpoint of another problem
    other = MechanicsModel(mf.grid_nodes((3, 3, 3), S), "blemker_muscle", fibres=np.tile([0, 0, 1.0], (27, 1)))
    with pytest.raises(InputError, match="another problem"):
        other.sequence(conditions(), TIMES, None, options=OPTS, checkpoint=seq.checkpoint)
    stale = SequenceCheckpoint(**{**seq.checkpoint.__dict__, "fingerprint": seq.checkpoint.fingerprint ^ 1})
    with pytest.raises(InputError, match="another problem"):
        run(checkpoint=stale)
    with pytest.raises(InputError, match="store"):
        run(store="some")
    with pytest.raises(InputError, match="activation"):
        m.set_activation(np.full(n, -0.1))
    with pytest.raises(InputError, match="not a sequence checkpoint"):
        SequenceCheckpoint.read(__file__)


def test_sequence_interrupt_returns_the_completed_output_times():
    out = check_interrupts("""
    import numpy as np
    from myoscale import meshfree as mf
    from myoscale.mechanics import MechanicsModel, NewtonOptions, fixed
    nodes = mf.grid_nodes((6, 4, 4), 0.5)
    n = nodes.n_nodes
    m = MechanicsModel(nodes, "blemker_muscle", fibres=np.tile([0, 0, 1.0], (n, 1)))
    t = np.arange(1, 100001) * 0.3
    try:
        m.sequence([fixed(lambda x: np.isclose(x[:, 2], 0.0))], t, lambda s: np.full(n, 0.1 + 0.05 * np.sin(s)),
                   options=NewtonOptions(), store="none")
    except myoscale.Interrupted as e:
        print("DONE", e.result.times.size, e.result.checkpoint.next)
        raise
    """, start_delay=4.0, need_result=True)
    line = next(ln for ln in out.splitlines() if ln.startswith("DONE"))
    _, done, nxt = line.split()
    assert int(done) == int(nxt) > 0


def test_an_interrupt_in_the_predictor_residual_checks_returns_the_completed_output_times():
    """Ctrl-C inside the predictor's residual checks (sequence.hpp; from the third output time on):
    the interrupt flag is raised (as the SIGINT hook does) by the activation of output 2, so the
    first poll after it is the predictor's; outputs 0 and 1 are returned, flagged, and the
    checkpoint resumes to the uninterrupted run bit for bit (nothing half-written)."""
    from myoscale import _core
    m = muscle()
    n = m.n_nodes

    armed = [True]

    def act(t):
        if t == TIMES[2] and armed[0]:  # once
            armed[0] = False
            _core._request_interrupt()
        return field(LEVELS[int(np.argmin(np.abs(TIMES - t)))], n)

    full = m.sequence(conditions(), TIMES, np.stack([field(a, n) for a in LEVELS]), tractions=tractions(),
                      options=OPTS, store="all")
    assert full.completed
    try:
        with pytest.raises(myoscale.Interrupted, match="predictor's residual checks before output time 2") as e:
            m.sequence(conditions(), TIMES, act, tractions=tractions(), options=OPTS, store="all")
    finally:
        _core._clear_interrupt()
    part = e.value.result
    assert part.times.tolist() == TIMES[:2].tolist() and part.checkpoint.next == 2
    assert np.array_equal(part.states, full.states[:2]) and np.array_equal(part.u, full.states[1])
    assert np.array_equal(part.checkpoint.previous_u, full.states[0])
    rest = m.sequence(conditions(), TIMES, act, tractions=tractions(), options=OPTS, store="all",
                      checkpoint=part.checkpoint)
    assert rest.completed and np.array_equal(rest.states, full.states[2:])


@pytest.mark.parametrize("kw, words", [
    (dict(checkpoint_every=-1), "checkpoint_every"),
    (dict(on_checkpoint=lambda r: True), "checkpoint_every >= 1"),
    (dict(checkpoint_every=2, on_checkpoint=3), "on_checkpoint must be a callable"),
    (dict(blas_threads=-1), "blas_threads"),
])
def test_in_run_checkpoint_and_blas_arguments_are_refused_by_name(sequence_run, kw, words):
    m, start, acts, seq = sequence_run
    with pytest.raises(InputError, match=words):
        m.sequence(conditions(), TIMES, acts, tractions=tractions(), initial=start.u,
                   options=NewtonOptions(load_steps=2), **kw)
