"""Regression tests of issue #10 for calcium, motor units and Huxley (items 1, 2, 6, 7, 9, 12)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError, _core
from myoscale import chemistry as ch
from myoscale import crossbridge as cb
from myoscale import motor_units as mu

from _interrupt import check_interrupts


def _raw_run(indptr, times):
    opts = _core.CalciumRunOptions(dt=0.001, n_steps=500)
    return _core.integrate_calcium(params=ch.calcium_parameters("rat"), indptr=np.asarray(indptr, dtype=np.int64),
                                   times=np.asarray(times, dtype=float), ca0=None, options=opts)


def test_item1_calcium_indptr_must_end_at_times_size():
    # The reproducer: node 1 has no pulses, indptr claims two -> refused, not read past the array.
    with pytest.raises(InputError, match="indptr"):
        ch.ArrivalLists(np.array([0, 2, 4]), np.array([0.1, 0.2]))
    with pytest.raises(InputError, match=r"entry 2 \(4\) exceeds the number of arrival times \(2\)"):
        _raw_run([0, 2, 4], [0.1, 0.2])
    # [0, 1, 3] used to quote a garbage value read out of bounds ("1.26e-321 follows 0.2").
    with pytest.raises(InputError) as e:
        _raw_run([0, 1, 3], [0.1, 0.2])
    assert "entry 2 (3) exceeds" in str(e.value) and "follows" not in str(e.value)
    with pytest.raises(InputError, match="indptr"):
        ch.ArrivalLists(np.array([0, 1, 3]), np.array([0.1, 0.2]))
    # the well-formed lists still give the single-node answers
    ok = ch.simulate_calcium([[0.1, 0.2], []], t_end=0.5, dt=0.001, allow_empty=True)
    alone = ch.simulate_calcium([[]], t_end=0.5, dt=0.001, allow_empty=True)
    assert ok.final_ca[1] == alone.final_ca[0]
    # pulse_train takes the same lists and the same checks
    with pytest.raises(InputError, match="exceeds"):
        _core.calcium_pulse_train(np.zeros(1), np.array([0, 2, 4]), np.array([0.1, 0.2]), 0.005, 0.001)


def test_item2_calcium_threads_are_capped():
    r = ch.simulate_calcium([[0.1]] * 4, t_end=0.1, dt=0.001, threads=100000)
    one = ch.simulate_calcium([[0.1]] * 4, t_end=0.1, dt=0.001, threads=1)
    np.testing.assert_array_equal(r.final_ca, one.final_ca)
    many = [[0.1 + 1e-4 * j] for j in range(1000)]  # several blocks
    np.testing.assert_array_equal(ch.simulate_calcium(many, t_end=0.1, dt=0.001, threads=10**5).final_ca,
                                  ch.simulate_calcium(many, t_end=0.1, dt=0.001, threads=1).final_ca)
    with pytest.raises(InputError, match="threads"):
        ch.simulate_calcium([[0.1]], t_end=0.1, dt=0.001, threads=0)


def test_item6_assign_nodes_to_units_seed_is_named():
    with pytest.raises(InputError, match="seed"):
        mu.assign_nodes_to_units(10, [1, 2, 3], seed=-1)
    with pytest.raises(InputError, match="seed"):
        mu.assign_nodes_to_units(10, [1, 2, 3], seed=1.5)


def test_item7_sizes_that_cannot_fit_are_refused_by_bytes():
    with pytest.raises(MemoryBudgetError, match="memory budget") as e:
        ch.simulate_calcium([[0.1]], t_end=1e8, dt=1e-3, record_every=1)  # 1e11 steps, 800 GB of history
    assert "calcium run" in str(e.value) and "GB" in str(e.value)
    with pytest.raises(MemoryBudgetError, match="spike trains"):
        mu.spike_trains([0, 1e7], [1e6, 1e6])
    with pytest.raises(MemoryBudgetError, match="FTFS history"):
        cb.solve_ftfs(10.0, 1e-3, 1e4, record_every=1)  # 1e7 steps of 501 nodes
    with pytest.raises(MemoryBudgetError, match="recruitment thresholds"):
        mu.recruitment_thresholds(10**12)
    myoscale.set_memory_budget(1e9)
    try:
        with pytest.raises(MemoryBudgetError, match="recruitment thresholds"):
            mu.recruitment_thresholds(10**9)  # 8 GB
        with pytest.raises(MemoryBudgetError):
            ch.simulate_calcium([[0.1]] * 1000, t_end=2e3, dt=1e-2, record_every=1)  # 1.6 GB of history
        # what fits still runs
        assert mu.recruitment_thresholds(1000).size == 1000
        assert cb.solve_ftfs(10.0, 1e-3, 0.05, record_every=1).snapshots.shape == (51, 501)
    finally:
        myoscale.set_memory_budget(None)


def test_item9_calcium_numeric_strings_are_refused():
    with pytest.raises(InputError, match="t_end"):
        ch.simulate_calcium([[0.1]], t_end="1", dt=0.001)
    with pytest.raises(InputError, match="dt"):
        ch.simulate_calcium([[0.1]], t_end=1.0, dt="0.001")
    with pytest.raises(InputError, match="t_end"):
        cb.solve_ftfs(10.0, 0.001, "0.2")


def test_item12_progress_stops_calcium_and_returns_the_partial_run():
    calls = []

    def progress(done, total):
        calls.append((done, total))
        return False

    r = ch.simulate_calcium([[0.1, 5.0]], t_end=100.0, dt=1e-5, record_every=10**6, window=(0.0, 100.0),
                            progress=progress)
    assert len(calls) == 1 and calls[0][1] == r.n_steps == 10**7
    assert r.steps_done == calls[0][0] < r.n_steps and not r.interrupted
    assert r.calcium.shape[0] == r.steps_done // 10**6 + 1
    assert r.stats.n_samples == r.steps_done + 1
    # the same as a run that ends there
    t_stop = r.steps_done * 1e-5
    ref = ch.simulate_calcium([[0.1, 5.0]], t_end=t_stop, dt=1e-5, record_every=10**6, window=(0.0, t_stop))
    assert ref.n_steps == r.steps_done
    np.testing.assert_array_equal(r.final_ca, ref.final_ca)
    np.testing.assert_array_equal(r.calcium, ref.calcium)
    np.testing.assert_array_equal(r.stats.mean_alpha, ref.stats.mean_alpha)
    # progress that returns None keeps going and sees the end
    seen = []
    ch.simulate_calcium([[0.1]], t_end=50.0, dt=1e-5, progress=lambda d, t: seen.append(d))
    assert seen[-1] == 5 * 10**6


def test_item12_progress_stops_huxley_solvers():
    r = cb.solve_ftfs(10.0, 0.001, 2.0, progress=lambda d, t: d < 512)
    assert r.steps_done == 512 and r.steps_requested == 2000 and not r.interrupted and r.t.size == 513
    full = cb.solve_ftfs(10.0, 0.001, 0.512)
    np.testing.assert_array_equal(r.n, full.n)
    np.testing.assert_array_equal(r.q1, full.q1)
    c = cb.solve_characteristic(10.0, 0.001, 2.0, progress=lambda d, t: d < 256)
    assert c.steps_done == 256


def test_item12_calcium_interrupt_returns_the_last_complete_state():
    check_interrupts("""
    from myoscale import chemistry as ch
    ch.simulate_calcium([[0.1 + 1e-3 * j] for j in range(2000)], t_end=1e4, dt=1e-3, window=(0, 1e4))
    """, need_result=True)


def test_item12_huxley_ftfs_interrupt():
    check_interrupts("""
    from myoscale import crossbridge as cb
    cb.solve_ftfs(10.0, 5e-5, 50.0, dx=0.001)
    """, need_result=True)


def test_item12_huxley_characteristic_interrupt():
    check_interrupts("""
    from myoscale import crossbridge as cb
    cb.solve_characteristic(0.001, 0.001, 1000.0, dx=0.0005)
    """, need_result=True)
