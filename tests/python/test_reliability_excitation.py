"""Regression tests for the excitation items of issue #10 (6, 7, 9, 12)."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale import _core
from myoscale.excitation import fitzhugh_nagumo as fhn
from myoscale.excitation import hodgkin_huxley as hh

from _interrupt import check_interrupts

FHN_CABLE = dict(length=2.0, dx=0.1, dt=0.004, t_end=1.0)


def test_item6_fhn_reaction_shape_mismatch_names_the_arguments():
    with pytest.raises(InputError, match=r"v and w .*\(3,\).*\(4,\)"):
        fhn.reaction(np.zeros(3), np.zeros(4))
    assert fhn.reaction(np.zeros((2, 1)), np.zeros(3)).shape == (2, 3)  # broadcasting still works


def test_item7_fhn_huge_cable_is_refused_by_bytes_quoting_both_sizes():
    with pytest.raises(MemoryBudgetError, match=r"needs [\d.]+ [kMGTPE]?B, above the memory budget of [\d.]+ [kMGTPE]?B"):
        fhn.solve_cable("S1", length=1e10, dx=1e-2, dt=0.01, t_end=1.0)


def test_item7_fhn_long_run_with_a_probe_is_refused_by_bytes():
    with pytest.raises(MemoryBudgetError, match="probe"):
        fhn.solve_cable("S1", length=1.0, dx=0.1, dt=0.01, t_end=1e12, probe_x=[0.5])
    # Without a probe nothing scales with the step count: the same length is accepted (and only validated here).
    with pytest.raises(InputError, match="t_end"):
        fhn.solve_cable("S1", length=1.0, dx=0.1, dt=0.01, t_end=1e300, probe_x=[0.5])


def test_item7_hh_refuses_by_bytes_not_by_counts():
    run = dict(length=1.0, dx=0.05, dt=0.01, t_end=1000.0)  # 1e5 steps: 1.2 MB of time levels and counts
    try:
        myoscale.set_memory_budget(1e6)
        with pytest.raises(MemoryBudgetError, match=r"Hodgkin-Huxley cable run .* above the memory budget of 1 MB"):
            hh.solve_cable(**run)
        myoscale.set_memory_budget(1e5)
        with pytest.raises(MemoryBudgetError, match="FHN cable run"):
            fhn.solve_cable("S1", length=1.0, dx=0.1, dt=0.01, t_end=100.0, probe_x=[0.5])
    finally:
        myoscale.set_memory_budget(None)
    with pytest.raises(MemoryBudgetError, match="Hodgkin-Huxley"):
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1e12)  # 1e14 levels (the old count limit said 2e9)


def test_item9_fhn_numeric_strings_are_refused():
    for name in ("dx", "dt", "t_end", "length", "stimulus_current", "tol"):
        kw = dict(FHN_CABLE)
        kw[name] = str(kw.get(name, 1e-10))
        with pytest.raises(InputError, match=name):
            fhn.solve_cable("S1", **kw)
    with pytest.raises(InputError, match="dx"):
        hh.solve_cable(length=1.0, dx="0.05", dt=0.01, t_end=1.0)


def test_item9_hh_absurd_stimulus_is_refused_by_its_declared_range():
    with pytest.raises(InputError, match=r"stimulus_current = 1e\+300 uA is outside \[-1000, 1000\]"):
        hh.solve_cable(stimulus_current=1e300)
    with pytest.raises(InputError, match="stimulus_current"):
        fhn.solve_cable("S1", **FHN_CABLE, stimulus_current=-1e300)
    # The bound itself is accepted and stays finite.
    r = hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1.0, stimulus_current=1000.0)
    assert np.isfinite(r.peak_V)


@pytest.mark.parametrize("scheme", ["ftcs", "pc", "btcs"])
def test_item12_fhn_schemes_stop_on_an_interrupt_with_the_last_complete_state(scheme):
    _core._request_interrupt()  # the sticky flag a Ctrl-C sets: seen at the first poll
    with pytest.raises(myoscale.Interrupted) as e:
        fhn.solve_cable("S1", **FHN_CABLE, scheme=scheme, probe_x=[1.0])
    r = e.value.result
    assert isinstance(r, fhn.CableResult) and r.interrupted and r.steps_done == 0
    assert r.probe_v.shape == (1, 1) and r.v_final.size == 21
    fhn.solve_cable("S1", **FHN_CABLE, scheme=scheme)  # the request was cleared: the next run completes


def test_item12_fhn_kernel_reaction_only_and_threshold_stop_on_an_interrupt():
    v, w = np.full(21, 1.2), np.full(21, -0.6)
    _core._request_interrupt()
    with pytest.raises(myoscale.Interrupted, match="FTCS kernel"):
        _core.fhn_ftcs_advance(fhn.parameter_set("S1"), 0.001, 0.1, v, w, 1000)
    _core._request_interrupt()
    with pytest.raises(myoscale.Interrupted) as e:
        fhn.reaction_only(0.6)
    assert isinstance(e.value.result, fhn.ReactionResult) and e.value.result.t.size == 1
    _core._request_interrupt()
    with pytest.raises(myoscale.Interrupted):
        fhn.firing_threshold("S2")
    _core._request_interrupt()
    with pytest.raises(myoscale.Interrupted) as e:
        hh.solve_cable(length=1.0, dx=0.05, dt=0.01, t_end=1.0)
    assert e.value.result.steps_done == 0 and e.value.result.interrupted


def test_item12_fhn_progress_callback_like_hh():
    seen = []

    def progress(done, total):
        seen.append((done, total))
        return done < 512

    r = fhn.solve_cable("S1", length=2.0, dx=0.1, dt=0.01, t_end=10.0, scheme="btcs", probe_x=[1.0],
                        progress=progress)
    assert seen == [(256, 1000), (512, 1000)]
    assert r.steps_done == 512 and not r.interrupted and r.probe_v.shape == (513, 1)


def test_item12_fhn_btcs_long_run_stops_within_2_s_of_sigint():
    check_interrupts("""
    from myoscale.excitation import fitzhugh_nagumo as fhn
    fhn.solve_cable("S1", length=50, dx=0.01, dt=0.01, t_end=1e5, scheme="btcs")
    """, need_result=True)


def test_item12_hh_long_run_stops_within_2_s_of_sigint():
    check_interrupts("""
    from myoscale.excitation import hodgkin_huxley as hh
    hh.solve_cable(length=3, dx=0.001, dt=0.001, t_end=1e4)
    """, need_result=True)
