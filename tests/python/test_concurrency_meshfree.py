"""Two Python threads on one meshfree object (issue #10): RKApproximation is immutable
after construction (the C++ evaluation is const and releases the GIL), so concurrent
shape-function and SCNI evaluations give the results of serial ones."""
import numpy as np

from myoscale import meshfree as mf
from _concurrency import run_in_threads as _run_in_threads


def test_two_threads_evaluate_one_rk_approximation():
    nodes = mf.grid_nodes((20, 20, 6), 0.1)
    rk, cells = mf.RKApproximation(nodes), mf.box_cells(nodes)
    p = np.random.default_rng(1).uniform(0, 1.9, size=(20000, 3))
    p[:, 2] *= 0.25
    ref_psi = rk.shape_functions(p, threads=2).psi
    ref_g = mf.smoothed_gradients(rk, cells, threads=2).grad
    a, b = _run_in_threads([lambda: rk.shape_functions(p, threads=2), lambda: mf.smoothed_gradients(rk, cells, threads=2)])
    assert (a.psi != ref_psi).nnz == 0
    assert all((x != y).nnz == 0 for x, y in zip(b.grad, ref_g))
