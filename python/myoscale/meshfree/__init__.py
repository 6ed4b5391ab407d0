"""Meshfree discretization: B-spline kernels, RK shape functions, SCNI (SPEC.md §7).

* rk:     kernels, node sets and support sizes, RK shape functions (CSR)      §7.1-7.2
* scni:   box and Voronoi integration cells, smoothed gradients (CSR)         §7.3
* linear: small SCNI assemblies (Poisson, small-strain elasticity) with
          Nitsche boundary conditions, the pattern the nonlinear solver follows
"""
from .rk import (  # noqa: F401
    SCATTERED_DILATION,
    GridInfo,
    NodeSet,
    RKApproximation,
    RKParameters,
    ShapeFunctions,
    check_nodes,
    grid_nodes,
    kernel,
    scattered_nodes,
)
from .scni import (  # noqa: F401
    IntegrationCells,
    PolytopeDomain,
    SmoothedGradients,
    box_cells,
    smoothed_gradients,
    voronoi_cells,
)
from .linear import (  # noqa: F401
    LinearSolution,
    SCNIDiscretization,
    box_quadrature,
    lame_parameters,
    scni_discretization,
    solve_elasticity,
    solve_poisson,
)
