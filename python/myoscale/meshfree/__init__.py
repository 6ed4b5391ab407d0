"""Meshfree discretization: B-spline kernels, RK shape functions, SCNI (SPEC.md §7).

* rk:   kernels, node sets and support sizes, RK shape functions (CSR)      §7.1-7.2
* scni: box, voxel-mask and Voronoi integration cells, smoothed gradients (CSR)    §7.3

The assemblies that use them are C++ (myoscale.mechanics.solver, SPEC.md §8).
"""
from .rk import (  # noqa: F401
    SCATTERED_DILATION,
    GridInfo,
    NodeSet,
    RKApproximation,
    RKParameters,
    ShapeFunctions,
    VoxelGrid,
    check_nodes,
    grid_nodes,
    kernel,
    scattered_nodes,
    voxel_nodes,
)
from .scni import (  # noqa: F401
    IntegrationCells,
    PolytopeDomain,
    SmoothedGradients,
    box_cells,
    smoothed_gradients,
    voronoi_cells,
    voxel_cells,
)
from . import rk as _rk, scni as _scni

__all__ = _rk.__all__ + _scni.__all__
