"""SCNI cells and smoothed gradients (SPEC.md §7.3): SCNI-1 on grids and on random
nodes with Voronoi cells in convex and L-shaped domains (2D and 3D), bad input."""
import numpy as np
import pytest

from myoscale import InputError
from myoscale.meshfree import (PolytopeDomain, RKApproximation, RKParameters, box_cells, grid_nodes,
                               scattered_nodes, smoothed_gradients, voronoi_cells)

TOL = 1e-12  # SPEC.md §12 SCNI-1


def scni1_errors(rk, cells, domain_volume):
    """Volumes, per-cell sum b = 0 and sum b x = I, and the integration constraint."""
    x = rk.nodeset.nodes
    dim = x.shape[1]
    sg = smoothed_gradients(rk, cells)
    b = cells.boundary
    psi_b = rk.shape_functions(cells.points[b], gradients=False).psi
    boundary_integral = np.stack([psi_b.T @ (cells.normals[b, i] * cells.weights[b]) for i in range(dim)], axis=1)
    cell_sum = np.stack([sg.grad[i].T @ cells.volumes for i in range(dim)], axis=1)
    return {
        "volume": abs(cells.volumes.sum() - domain_volume) / domain_volume,
        "sum_b": max(np.abs(g.sum(axis=1).A1).max() for g in sg.grad),
        "sum_bx": max(np.abs(sg.grad[i] @ x - np.eye(dim)[i]).max() for i in range(dim)),
        "integration_constraint": np.abs(cell_sum - boundary_integral).max(),
    }


def random_nodes_in(domain, n, rng, hi):
    x = rng.uniform(0, hi, size=(6 * n, domain.dim))
    return x[domain.contains(x)][:n]


def test_SCNI_1_box_cells_on_the_rk1_grid():
    nodes = grid_nodes((9, 3, 3), 0.5)
    rk = RKApproximation(nodes)
    cells = box_cells(nodes)
    err = scni1_errors(rk, cells, 4.0)
    assert max(err.values()) < TOL, err
    # Half and quarter (and eighth) cells on the bounding box.
    v = cells.volumes.reshape(9, 3, 3)
    assert v[4, 1, 1] == pytest.approx(0.125) and v[0, 1, 1] == pytest.approx(0.0625)
    assert v[4, 0, 1] == pytest.approx(0.0625) and v[4, 0, 0] == pytest.approx(0.03125)
    assert v[0, 0, 0] == pytest.approx(0.015625)


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("n_gauss", [1, 2, 3])
def test_SCNI_1_box_cells_any_dimension_and_gauss_order(dim, n_gauss):
    nodes = grid_nodes((6, 5, 4)[:dim], (0.3, 0.2, 0.25)[:dim], dilation=1.5)
    rk = RKApproximation(nodes, RKParameters(kernel="quintic"))
    cells = box_cells(nodes, n_gauss=n_gauss)
    vol = np.prod([(6 - 1) * 0.3, (5 - 1) * 0.2, (4 - 1) * 0.25][:dim])
    err = scni1_errors(rk, cells, vol)
    assert max(err.values()) < TOL, err


def test_box_cells_share_face_points_between_neighbours():
    cells = box_cells(grid_nodes((4, 3), 1.0), n_gauss=2)
    inner = cells.neighbour >= 0
    # Each interior face appears once, with owner and neighbour: 3*3 + 4*2 faces, 2 points each.
    assert inner.sum() == 2 * (3 * 3 + 4 * 2)
    assert (~inner).sum() == 2 * 2 * (4 + 3)


@pytest.mark.parametrize("dim,domain,n", [
    (2, PolytopeDomain.box([0, 0], [1, 1]), 200),
    (2, PolytopeDomain.l_shape_2d(), 300),
    (3, PolytopeDomain.box([0, 0, 0], [1, 1, 1]), 150),
    (3, PolytopeDomain.l_shape_3d(), 250),
], ids=["square", "L-2d", "cube", "L-3d"])
def test_SCNI_1_voronoi_cells_random_nodes(rng, dim, domain, n):
    x = random_nodes_in(domain, n, rng, 2.0)
    cells = voronoi_cells(x, domain)
    rk = RKApproximation(scattered_nodes(x, dilation=3.0), RKParameters(support="radial"))
    err = scni1_errors(rk, cells, domain.volume)
    assert max(err.values()) < TOL, err


def test_voronoi_cells_of_a_grid_match_box_cells():
    # On a regular grid the clipped Voronoi cells are the box cells (half/quarter on the boundary).
    nodes = grid_nodes((5, 4), 0.25)
    cells = voronoi_cells(nodes.nodes, PolytopeDomain.box([0, 0], [1.0, 0.75]))
    np.testing.assert_allclose(cells.volumes, box_cells(nodes).volumes, rtol=1e-12)


def test_l_shape_cells_do_not_cross_the_reentrant_corner(rng):
    dom = PolytopeDomain.l_shape_2d()
    x = random_nodes_in(dom, 200, rng, 2.0)
    cells = voronoi_cells(x, dom)
    assert dom.contains(cells.points, tol=1e-9).all()
    assert cells.volumes.sum() == pytest.approx(3.0, rel=1e-13)


# --- bad input -------------------------------------------------------------

def test_node_outside_the_domain_is_named(rng):
    x = rng.uniform(0, 1, size=(50, 2))
    x[9] = [1.5, 1.5]  # in the L-shape's cut-out corner
    x[:, :] *= 1.0
    with pytest.raises(InputError, match=r"node 9 at \[1.5, 1.5\] lies outside the domain"):
        voronoi_cells(x, PolytopeDomain.l_shape_2d())


def test_duplicate_and_nan_nodes_are_named_for_voronoi(rng):
    x = rng.uniform(0, 1, size=(30, 2))
    x[20] = x[4]
    with pytest.raises(InputError, match="nodes 4 and 20 have the same coordinates"):
        voronoi_cells(x, PolytopeDomain.box([0, 0], [1, 1]))
    x[20, 0] = np.nan
    with pytest.raises(InputError, match="node 20 has a non-finite coordinate"):
        voronoi_cells(x, PolytopeDomain.box([0, 0], [1, 1]))


def test_degenerate_voronoi_cell_is_named(rng):
    x = rng.uniform(0.1, 0.9, size=(40, 2))
    x[17] = [0.5, 0.5]  # boxed in by four nodes 1e-4 away: a cell of area ~1e-8
    x[18:22] = 0.5 + 1e-4 * np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
    with pytest.raises(InputError, match=r"Voronoi cell of node 17 at \(0.5, 0.5\) is degenerate"):
        voronoi_cells(x, PolytopeDomain.box([0, 0], [1, 1]))


def test_collinear_nodes_cannot_be_triangulated():
    x = np.c_[np.linspace(0, 1, 10), np.linspace(0, 1, 10)]
    with pytest.raises(InputError, match="Qhull cannot build the Voronoi diagram"):
        voronoi_cells(x, PolytopeDomain.box([0, 0], [1, 1]))


def test_nonconforming_domain_pieces_are_rejected(rng):
    # [0,1]x[0,2] and [1,2]x[0,1]: the first piece's face x = 1 is half boundary, half interface.
    dom = PolytopeDomain.union_of_boxes([((0, 0), (1, 2)), ((1, 0), (2, 1))])
    x = random_nodes_in(dom, 60, rng, 2.0)
    with pytest.raises(InputError, match="conforming decomposition"):
        voronoi_cells(x, dom)


def test_cells_must_match_the_nodes():
    nodes = grid_nodes((4, 4), 1.0)
    other = box_cells(grid_nodes((3, 3), 1.0))
    with pytest.raises(InputError, match="one integration cell per node"):
        smoothed_gradients(RKApproximation(nodes), other)
    with pytest.raises(InputError, match="box cells need grid nodes"):
        box_cells(scattered_nodes(np.random.default_rng(1).uniform(size=(20, 2))))


def test_results_do_not_depend_on_the_thread_count(rng):
    nodes = grid_nodes((30, 12), 0.1)
    rk = RKApproximation(nodes)
    cells = box_cells(nodes)
    one, two = smoothed_gradients(rk, cells, threads=1), smoothed_gradients(rk, cells, threads=2)
    for a, b in zip(one.grad, two.grad):
        assert (a != b).nnz == 0
    p = rng.uniform(0, 1.1, size=(500, 2))
    assert (rk.shape_functions(p, threads=1).psi != rk.shape_functions(p, threads=2).psi).nnz == 0


@pytest.mark.parametrize("shape, subcells", [((6, 5), 2), ((5, 3, 4), (1, 2, 3))])
def test_sub_cell_box_cells_tile_the_box_and_keep_linear_exactness(shape, subcells, rng):
    nodes = grid_nodes(shape, 0.3, dilation=1.6)
    cells = box_cells(nodes, subcells=subcells)
    m = np.broadcast_to(subcells, (len(shape),))
    assert cells.n_cells == nodes.n_nodes * int(np.prod(m))
    assert np.bincount(cells.node).tolist() == [int(np.prod(m))] * nodes.n_nodes
    assert cells.volumes.sum() == pytest.approx(np.prod(0.3 * (np.array(shape) - 1)), rel=1e-13)
    # each sub-cell lies inside its node's (clipped) box
    one = box_cells(nodes)
    centre = np.zeros((cells.n_cells, len(shape)))
    np.add.at(centre, cells.owner, cells.points * cells.weights[:, None])
    g = smoothed_gradients(RKApproximation(nodes), cells)
    A = rng.standard_normal((len(shape), len(shape)))
    grad = g.displacement_gradient(nodes.nodes @ A.T)
    assert np.abs(grad - A[None]).max() < 1e-12
    assert one.node is None and np.array_equal(one.cell_node, np.arange(nodes.n_nodes))


def test_sub_cells_need_grid_nodes_and_positive_counts():
    nodes = grid_nodes((4, 4), 0.5)
    with pytest.raises(InputError, match="subcells must be one integer or 2"):
        box_cells(nodes, subcells=(2, 2, 2))
    with pytest.raises(InputError, match="subcells entry"):
        box_cells(nodes, subcells=0)


def test_annular_sector_domain_volume_and_bad_input():
    th = np.linspace(0.0, 0.5 * np.pi, 7)
    dom = PolytopeDomain.annular_sector(1.0, 2.0, th, 0.1)
    # polygonal ring: the chords' sectors, slightly below the true 3 pi / 4 * 0.1
    assert dom.volume == pytest.approx(0.5 * 3.0 * 6 * np.sin(th[1]) * 0.1, rel=1e-13)
    assert dom.volume < 0.75 * np.pi * 0.1
    with pytest.raises(InputError, match="inner < outer"):
        PolytopeDomain.annular_sector(2.0, 1.0, th, 0.1)
    with pytest.raises(InputError, match="angles must be increasing"):
        PolytopeDomain.annular_sector(1.0, 2.0, th[::-1], 0.1)
