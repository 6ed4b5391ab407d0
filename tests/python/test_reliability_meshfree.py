"""Regression tests of the issue-#10 items of myoscale.meshfree (SPEC.md §7)."""
import dataclasses
import threading
import time

import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale import _core
from myoscale import meshfree as mf

from _interrupt import check_interrupts


def test_item6_smoothed_gradients_refuse_float_cell_nodes():
    nodes = mf.grid_nodes((3, 3), 1.0)
    rk, cells = mf.RKApproximation(nodes), mf.box_cells(nodes)
    with pytest.raises(InputError, match="cells.node"):
        mf.smoothed_gradients(rk, dataclasses.replace(cells, node=np.arange(9) + 0.5))


def test_item7_grid_nodes_and_shape_functions_are_estimated_before_allocating():
    with pytest.raises(MemoryBudgetError, match="grid_nodes.*needs"):
        mf.grid_nodes((100000,) * 3, 1.0)
    rk = mf.RKApproximation(mf.grid_nodes((10, 10), 0.1))
    cells = mf.box_cells(rk.nodeset)
    myoscale.set_memory_budget(10_000)
    try:
        with pytest.raises(MemoryBudgetError, match="smoothed gradients of 100 cells"):
            mf.smoothed_gradients(rk, cells)
        with pytest.raises(MemoryBudgetError, match="shape functions at 2000 points"):
            rk.shape_functions(np.full((2000, 2), 0.45))
        with pytest.raises(MemoryBudgetError, match="box cells"):
            mf.box_cells(rk.nodeset)
    finally:
        myoscale.set_memory_budget(None)


def test_item8_duplicate_nodes_3_and_5_are_named_as_such():
    x = np.random.default_rng(3).uniform(size=(20, 2))
    x[5] = x[3]
    with pytest.raises(InputError, match="nodes 3 and 5 have the same coordinates"):
        mf.scattered_nodes(x)
    x = np.random.default_rng(3).uniform(size=(20, 2))
    x[3] = x[5]  # the same pair, the other way round
    with pytest.raises(InputError, match="nodes 3 and 5 have the same coordinates"):
        mf.scattered_nodes(x)


def test_item8_voronoi_min_volume_fraction_nan_names_the_parameter():
    x = np.random.default_rng(3).uniform(0.05, 0.95, size=(20, 2))
    dom = mf.PolytopeDomain.box([0, 0], [1, 1])
    with pytest.raises(InputError, match="min_volume_fraction"):
        mf.voronoi_cells(x, dom, min_volume_fraction=np.nan)
    with pytest.raises(InputError, match="min_volume_fraction"):
        mf.voronoi_cells(x, dom, min_volume_fraction=1.5)


def test_item9_grid_shape_must_be_integers():
    with pytest.raises(InputError, match="shape"):
        mf.grid_nodes((2.7, 3, 3), 1.0)
    with pytest.raises(InputError, match="shape"):
        mf.grid_nodes("333", 1.0)
    assert mf.grid_nodes(np.array([2, 3, 3]), 1.0).n_nodes == 18  # NumPy integers are integers


def test_item9_negative_threads_are_refused():
    nodes = mf.grid_nodes((3, 3), 1.0)
    rk = mf.RKApproximation(nodes)
    with pytest.raises(InputError, match="threads"):
        rk.shape_functions([[0.5, 0.5]], threads=-1)
    with pytest.raises(InputError, match="threads"):
        mf.smoothed_gradients(rk, mf.box_cells(nodes), threads=-5)


def test_item9_rk_parameters_have_no_dilation():
    """The supports (dilation) belong to the NodeSet; RKParameters refuses the field."""
    with pytest.raises(InputError, match="dilation"):
        mf.RKParameters(dilation=2.0)
    p = mf.RKParameters(kernel="quintic", support="radial")
    assert p.as_dict() == {"kernel": "quintic", "support": "radial", "basis": "linear", "rcond_min": 1e-10}


def _interrupt_after(seconds, call):
    """Run call() while another thread sets the core's interrupt flag after `seconds`
    (what the SIGINT hook does); the flag is cleared afterwards whatever happened."""
    timer = threading.Timer(seconds, _core._request_interrupt)
    timer.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(myoscale.Interrupted):
            call()
        return time.monotonic() - t0
    finally:
        timer.cancel()
        _core._clear_interrupt()


# Shape functions and Voronoi cells are output-bound (a second of evaluation is ~10^7
# node-point pairs, hundreds of MB): their row loops are tested with the interrupt flag set
# from a thread mid-run; SCNI gradients (compute-bound) with SIGINT to a child process.
def test_item12_shape_functions_poll_for_interrupts():
    rk = mf.RKApproximation(mf.grid_nodes((12, 12, 12), 0.1, dilation=2.0), mf.RKParameters(basis="quadratic"))
    p = np.random.default_rng(0).uniform(0.1, 1.0, size=(20_000, 3))  # interior: the corners are ill-conditioned
    elapsed = _interrupt_after(0.1, lambda: [rk.shape_functions(p, threads=1) for _ in range(50)])
    assert elapsed < 5.0
    assert rk.shape_functions(p[:10]).psi.shape == (10, 1728)  # the flag was cleared


def test_item12_voronoi_cells_poll_for_interrupts():
    x = np.random.default_rng(0).uniform(0, 1, size=(4000, 3))
    box = mf.PolytopeDomain.box([0, 0, 0], [1, 1, 1])
    elapsed = _interrupt_after(0.1, lambda: [mf.voronoi_cells(x, box, n_gauss=5) for _ in range(50)])
    assert elapsed < 5.0


def test_item12_smoothed_gradients_are_interruptible():
    # One call sized to last ~15 s on this machine (timed on a small grid first: the cost is
    # ~n^3); the delay covers the imports and the set-up on a loaded machine.
    check_interrupts("""
    import time
    from myoscale import meshfree as mf

    def setup(n):
        nodes = mf.grid_nodes((n, n, n), 0.1, dilation=2.5)
        return mf.RKApproximation(nodes), mf.box_cells(nodes, n_gauss=5)

    rk, cells = setup(8)
    t = time.perf_counter()
    mf.smoothed_gradients(rk, cells, threads=1)
    n = int(min(34, max(12, 8 * (15.0 / max(time.perf_counter() - t, 1e-3)) ** (1 / 3))))
    rk, cells = setup(n)
    mf.smoothed_gradients(rk, cells, threads=1)
    """, start_delay=8.0)
