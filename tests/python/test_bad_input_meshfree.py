"""Bad input to every public callable of myoscale.meshfree (issue #10; format: _bad_input.py)."""
import dataclasses

import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale import meshfree as mf

from _bad_input import Case, run_case

GRID = mf.grid_nodes((4, 4), 0.5)
RK = mf.RKApproximation(GRID)
CELLS = mf.box_cells(GRID)
SQUARE = mf.PolytopeDomain.box([0, 0], [1, 1])
G30 = mf.grid_nodes((30, 30), 0.1)
X = np.random.default_rng(3).uniform(0.05, 0.95, size=(20, 2))
VOX = mf.voxel_nodes(np.ones((4, 3, 3), dtype=bool), 0.5, dilation=1.5)
VOX_RK = mf.RKApproximation(VOX)


def with_budget(nbytes, call):
    """Run call() under a small memory budget (reset afterwards)."""
    myoscale.set_memory_budget(nbytes)
    try:
        return call()
    finally:
        myoscale.set_memory_budget(None)


def duplicate_3_and_5():
    x = X.copy()
    x[5] = x[3]
    return x


P = "myoscale.meshfree."
CASES = [
    # rk
    Case(P + "grid_nodes", lambda: mf.grid_nodes((2.7, 3, 3), 1.0), InputError, "shape", "float entry"),
    Case(P + "grid_nodes", lambda: mf.grid_nodes("333", 1.0), InputError, "shape", "string"),
    Case(P + "grid_nodes", lambda: mf.grid_nodes((100000,) * 3, 1.0), MemoryBudgetError, "grid_nodes", "huge"),
    Case(P + "grid_nodes", lambda: mf.grid_nodes((3, 3), "0.5"), InputError, "spacing", "string spacing"),
    Case(P + "grid_nodes", lambda: mf.grid_nodes((3, 3), 0.5, dilation=np.nan), InputError, "dilation", "nan"),
    Case(P + "grid_nodes", lambda: mf.grid_nodes((3, 3), 0.5, origin=[0, 0, 0]), InputError, "origin", "shape"),
    Case(P + "scattered_nodes", lambda: mf.scattered_nodes(duplicate_3_and_5()), InputError, "nodes 3 and 5",
         "duplicates"),
    Case(P + "scattered_nodes", lambda: mf.scattered_nodes(X, k=0), InputError, "k", "k = 0"),
    Case(P + "scattered_nodes", lambda: mf.scattered_nodes(X, dilation="2"), InputError, "dilation", "string"),
    Case(P + "check_nodes", lambda: mf.check_nodes(np.zeros((5, 4))), InputError, "nodes", "4D"),
    Case(P + "check_nodes", lambda: mf.check_nodes(np.full((5, 2), np.inf)), InputError, "node 0", "inf"),
    Case(P + "check_nodes", lambda: mf.check_nodes([["a", "b"]] * 4), InputError, "nodes", "strings"),
    Case(P + "kernel", lambda: mf.kernel([0.1], kind="gauss"), InputError, "kind", "unknown kind"),
    Case(P + "kernel", lambda: mf.kernel([np.nan]), InputError, "z", "nan"),
    Case(P + "kernel", lambda: mf.kernel("0.1"), InputError, "z", "string"),
    Case(P + "RKParameters", lambda: mf.RKParameters(dilation=2.0), InputError, "dilation", "no dilation field"),
    Case(P + "RKParameters", lambda: mf.RKParameters(kernel=3), InputError, "kernel", "int kernel"),
    Case(P + "RKParameters", lambda: mf.RKParameters(rcond_min="1e-10"), InputError, "rcond_min", "string"),
    Case(P + "RKParameters", lambda: mf.RKApproximation(GRID, mf.RKParameters(rcond_min=1.5)), InputError,
         "rcond_min", "out of range"),
    Case(P + "RKApproximation", lambda: mf.RKApproximation(GRID.nodes), InputError, "nodeset", "array"),
    Case(P + "RKApproximation", lambda: mf.RKApproximation(GRID, "cubic"), InputError, "params", "string"),
    Case(P + "RKApproximation", lambda: RK.shape_functions([[0.1, 0.2]], threads=-1), InputError, "threads",
         "negative threads"),
    Case(P + "RKApproximation", lambda: RK.shape_functions([[0.1, 0.2]], gradients="yes"), InputError,
         "gradients", "string flag"),
    Case(P + "RKApproximation", lambda: RK.shape_functions([[0.1, 0.2, 0.3]]), InputError, "points", "3D points"),
    Case(P + "RKApproximation", lambda: with_budget(1000, lambda: RK.shape_functions(np.full((1000, 2), 0.5))),
         MemoryBudgetError, "shape functions", "budget"),
    Case(P + "NodeSet", lambda: mf.RKApproximation(mf.NodeSet(X[:4], np.ones((3, 2)))), InputError, "support",
         "support rows"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.ones((3, 3)) * 0.5, 1.0), InputError, "mask", "float mask"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.full((3, 3), 2), 1.0), InputError, "mask", "values 2"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.ones((3, 1), bool), 1.0), InputError, "voxels per direction",
         "one voxel thick"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.zeros((3, 3), bool), 1.0), InputError, "empty", "empty mask"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.ones((3, 3), bool), (1.0, -1.0)), InputError, "spacing",
         "negative spacing"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.ones((3, 3), bool), 1.0, origin=[0, np.nan]), InputError,
         "origin", "nan origin"),
    Case(P + "voxel_nodes", lambda: mf.voxel_nodes(np.ones((3, 3), bool), 1.0, dilation=0), InputError, "dilation",
         "zero dilation"),
    Case(P + "voxel_nodes", lambda: with_budget(1000, lambda: mf.voxel_nodes(np.ones((30, 30), bool), 1.0)),
         MemoryBudgetError, "voxel_nodes", "budget"),
    Case(P + "VoxelGrid", lambda: mf.voxel_cells(GRID), InputError, "voxel nodes", "grid nodes"),
    Case(P + "RKApproximation", lambda: VOX_RK.node_shape_functions(patterns="yes"), InputError, "patterns",
         "string patterns"),
    Case(P + "RKApproximation", lambda: VOX_RK.node_shape_functions(threads=0), InputError, "threads", "zero threads"),
    # scni
    Case(P + "voxel_cells", lambda: mf.voxel_cells(VOX.nodes), InputError, "nodeset", "array"),
    Case(P + "voxel_cells", lambda: mf.voxel_cells(VOX, n_gauss=1.5), InputError, "n_gauss", "float"),
    Case(P + "voxel_cells", lambda: mf.voxel_cells(VOX, n_gauss=7), InputError, "n_gauss", "7"),
    Case(P + "voxel_cells", lambda: with_budget(1000, lambda: mf.voxel_cells(VOX)), MemoryBudgetError,
         "voxel cells", "budget"),
    Case(P + "smoothed_gradients", lambda: mf.smoothed_gradients(VOX_RK, mf.voxel_cells(VOX), patterns=1),
         InputError, "patterns", "int patterns"),
    Case(P + "box_cells", lambda: mf.box_cells(GRID.nodes), InputError, "nodeset", "array"),
    Case(P + "box_cells", lambda: mf.box_cells(GRID, n_gauss=0), InputError, "n_gauss", "zero"),
    Case(P + "box_cells", lambda: mf.box_cells(GRID, subcells=1.5), InputError, "subcells", "float"),
    Case(P + "box_cells", lambda: mf.box_cells(GRID, subcells="2"), InputError, "subcells", "string"),
    Case(P + "box_cells", lambda: with_budget(1000, lambda: mf.box_cells(G30)),
         MemoryBudgetError, "box cells", "budget"),
    Case(P + "smoothed_gradients", lambda: mf.smoothed_gradients(RK, CELLS, threads=-5), InputError, "threads",
         "negative threads"),
    Case(P + "smoothed_gradients", lambda: mf.smoothed_gradients(GRID, CELLS), InputError, "rk", "not an RK"),
    Case(P + "smoothed_gradients", lambda: mf.smoothed_gradients(RK, GRID), InputError, "cells", "not cells"),
    Case(P + "smoothed_gradients", lambda: with_budget(1000, lambda: mf.smoothed_gradients(RK, CELLS)),
         MemoryBudgetError, "smoothed gradients", "budget"),
    Case(P + "IntegrationCells",
         lambda: mf.smoothed_gradients(RK, dataclasses.replace(CELLS, node=np.arange(16) + 0.5)), InputError,
         "cells.node", "float node"),
    Case(P + "IntegrationCells",
         lambda: mf.smoothed_gradients(RK, dataclasses.replace(CELLS, owner=CELLS.owner + 0.5)), InputError,
         "cells.owner", "float owner"),
    Case(P + "IntegrationCells",
         lambda: mf.smoothed_gradients(RK, dataclasses.replace(CELLS, weights=CELLS.weights[:-1])), InputError,
         "cells.weights", "short weights"),
    Case(P + "voronoi_cells", lambda: mf.voronoi_cells(X, SQUARE, min_volume_fraction=np.nan), InputError,
         "min_volume_fraction", "nan"),
    Case(P + "voronoi_cells", lambda: mf.voronoi_cells(X, SQUARE, min_volume_fraction=2.0), InputError,
         "min_volume_fraction", "above 1"),
    Case(P + "voronoi_cells", lambda: mf.voronoi_cells(X, SQUARE, n_gauss=9), InputError, "n_gauss", "9"),
    Case(P + "voronoi_cells", lambda: mf.voronoi_cells(X, "square"), InputError, "domain", "string domain"),
    Case(P + "PolytopeDomain", lambda: mf.PolytopeDomain.box([0, 0], [0, 1]), InputError, "box", "empty box"),
    Case(P + "PolytopeDomain", lambda: mf.PolytopeDomain.annular_sector(2.0, 1.0, [0, 0.5], 0.1), InputError,
         "inner", "inner > outer"),
]

EXEMPT = {
    P + "GridInfo": "result container built by grid_nodes",
    P + "ShapeFunctions": "result container built by RKApproximation.shape_functions",
    P + "SmoothedGradients": "result container built by smoothed_gradients",
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_bad_input(case):
    run_case(case)


def test_parallel_entry_points_accept_huge_thread_counts():
    """threads = 10**5 is capped in C++ (core/parallel.hpp), never passed to OpenMP raw."""
    p = np.random.default_rng(0).uniform(0, 1.5, size=(300, 2))
    a = RK.shape_functions(p, threads=10 ** 5)
    b = RK.shape_functions(p, threads=1)
    assert (a.psi != b.psi).nnz == 0
    g = mf.smoothed_gradients(RK, CELLS, threads=10 ** 5)
    assert (g.grad[0] != mf.smoothed_gradients(RK, CELLS, threads=1).grad[0]).nnz == 0


def test_pattern_paths_accept_huge_thread_counts():
    cells = mf.voxel_cells(VOX)
    a = mf.smoothed_gradients(VOX_RK, cells, threads=10 ** 5)
    b = mf.smoothed_gradients(VOX_RK, cells, threads=1)
    assert a.patterns == b.patterns and (a.grad[0] != b.grad[0]).nnz == 0
    s = VOX_RK.node_shape_functions(threads=10 ** 5)
    assert (s.psi != VOX_RK.node_shape_functions(threads=1).psi).nnz == 0
