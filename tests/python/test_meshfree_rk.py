"""RK shape functions (SPEC.md §7.1-7.2): kernels, RK-1 reproducing conditions, bad input."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError
from myoscale.meshfree import (RKApproximation, RKParameters, grid_nodes, kernel, scattered_nodes)

TOL = 1e-12  # SPEC.md §12 RK-1


def rk1_grid(**kw):
    # SPEC.md §7.2 RK-1: the 9 x 3 x 3 grid of [0, 4] x [0, 1] x [0, 1] (spacing 0.5).
    return grid_nodes((9, 3, 3), 0.5, dilation=kw.pop("dilation", 1.5)), RKParameters(**kw)


def reproduction_errors(rk, points, quadratic=False):
    sf = rk.shape_functions(points)
    X = rk.nodeset.nodes
    dim = X.shape[1]
    err = {
        "sum_psi": np.abs(sf.psi.sum(axis=1).A1 - 1).max(),
        "psi_x": np.abs(sf.psi @ X - points).max(),
        "grad_x": max(np.abs(sf.grad[i] @ X - np.eye(dim)[i]).max() for i in range(dim)),
        "sum_grad": max(np.abs(sf.grad[i].sum(axis=1).A1).max() for i in range(dim)),
    }
    if quadratic:
        # Quadratic monomials about the domain centre c (any complete quadratic
        # basis is equivalent; centring keeps the values O(1) like RK-1's).
        c = 0.5 * (X.min(axis=0) + X.max(axis=0))
        Xc, Pc = X - c, points - c
        q = 0.0
        for a in range(dim):
            for b in range(dim):
                xx = Xc[:, a] * Xc[:, b]
                q = max(q, np.abs(sf.psi @ xx - Pc[:, a] * Pc[:, b]).max())
                for i in range(dim):
                    exact = (i == a) * Pc[:, b] + (i == b) * Pc[:, a]
                    q = max(q, np.abs(sf.grad[i] @ xx - exact).max())
        err["quadratic"] = q
    return err


@pytest.mark.parametrize("kern", ["cubic", "quintic"])
@pytest.mark.parametrize("support", ["box", "radial"])
def test_RK_1_grid_reproducing_conditions(rng, kern, support):
    nodes, params = rk1_grid(kernel=kern, support=support)
    rk = RKApproximation(nodes, params)
    pts = rng.uniform([0, 0, 0], [4, 1, 1], size=(300, 3))
    err = reproduction_errors(rk, pts)
    assert max(err.values()) < TOL, err


def test_RK_1_quadratic_basis_reproduces_quadratics_on_grid(rng):
    # d = 2.5: with only 3 nodes across y and z, d = 2 leaves points near y = 0
    # covered by two y-layers (the third sits exactly on the support edge).
    nodes, params = rk1_grid(basis="quadratic", dilation=2.5)
    rk = RKApproximation(nodes, params)
    pts = rng.uniform([0, 0, 0], [4, 1, 1], size=(200, 3))
    err = reproduction_errors(rk, pts, quadratic=True)
    assert max(err.values()) < TOL, err


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_RK_1_grids_in_1d_2d_3d(rng, dim):
    nodes = grid_nodes((7,) * dim, 0.25, dilation=1.5)
    rk = RKApproximation(nodes)
    pts = rng.uniform(0, 1.5, size=(100, dim))
    assert max(reproduction_errors(rk, pts).values()) < TOL


@pytest.mark.parametrize("dim,basis,d", [(2, "linear", 2.5), (3, "linear", 2.5),
                                         (2, "quadratic", 3.5), (3, "quadratic", 5.0)])
def test_RK_1_random_nodes_reproducing_conditions(rng, dim, basis, d):
    # Random nodes have clusters and voids, so they need larger dilations than
    # grids for well-conditioned moment matrices; the quadratic basis in 3D
    # needs d = 5 (k = 6) to keep the gradient sums at 1e-12 (d = 3.5: 1.4e-12).
    hi = np.array([4.0, 1.0, 1.0][:dim])
    x = rng.uniform(0, hi, size=(600 if dim == 3 else 300, dim))  # random, not jittered
    rk = RKApproximation(scattered_nodes(x, dilation=d), RKParameters(basis=basis, support="radial"))
    pts = rng.uniform(0, hi, size=(200, dim))
    err = reproduction_errors(rk, pts, quadratic=basis == "quadratic")
    assert max(err.values()) < TOL, err


def test_shape_functions_form_a_partition_of_unity_with_csr_layout(rng):
    nodes, params = rk1_grid()
    rk = RKApproximation(nodes, params)
    sf = rk.shape_functions(rng.uniform([0, 0, 0], [4, 1, 1], size=(50, 3)))
    assert sf.psi.shape == (50, 81) and len(sf.grad) == 3
    assert sf.psi.has_sorted_indices
    assert (sf.grad[0].indptr == sf.psi.indptr).all()
    # Interior points of a d = 1.5 box grid see 3 or 4 nodes per direction.
    assert 8 <= np.diff(sf.psi.indptr).min() and np.diff(sf.psi.indptr).max() <= 64
    only = rk.shape_functions(rng.uniform(0, 1, (5, 3)), gradients=False)
    assert only.grad == []


def test_gradients_match_finite_differences(rng):
    nodes, params = rk1_grid(kernel="quintic")
    rk = RKApproximation(nodes, params)
    x = rng.uniform([0.3, 0.2, 0.2], [3.7, 0.8, 0.8], size=(5, 3))
    sf = rk.shape_functions(x)
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd = (rk.shape_functions(x + e, False).psi - rk.shape_functions(x - e, False).psi) / (2 * h)
        assert np.abs((fd - sf.grad[i]).toarray()).max() < 1e-7


def test_kernels_match_spec_formulas():
    z = np.linspace(0, 1.2, 121)
    phi, dphi = kernel(z, "cubic")
    ref = np.where(z <= 0.5, 2 / 3 - 4 * z**2 + 4 * z**3,
                   np.where(z <= 1, 4 / 3 - 4 * z + 4 * z**2 - 4 / 3 * z**3, 0))
    np.testing.assert_allclose(phi, ref, atol=1e-15)
    q, dq = kernel(z, "quintic")
    p5 = lambda t: np.where(t > 0, t, 0) ** 5  # noqa: E731
    np.testing.assert_allclose(q, p5(3 - 3 * z) - 6 * p5(2 - 3 * z) + 15 * p5(1 - 3 * z), atol=1e-12)
    h = 1e-7
    zz = np.array([0.1, 0.3, 0.45, 0.6, 0.8, 0.95])
    for kind in ("cubic", "quintic"):
        fd = (kernel(zz + h, kind)[0] - kernel(zz - h, kind)[0]) / (2 * h)
        np.testing.assert_allclose(kernel(zz, kind)[1], fd, rtol=1e-6, atol=1e-8)


# --- bad input -------------------------------------------------------------

def test_nan_node_is_named():
    x = np.random.default_rng(0).uniform(size=(20, 2))
    x[7, 1] = np.nan
    with pytest.raises(InputError, match="node 7"):
        scattered_nodes(x)


def test_duplicate_nodes_are_named():
    x = np.random.default_rng(0).uniform(size=(20, 2))
    x[12] = x[3]
    with pytest.raises(InputError, match="nodes 3 and 12 have the same coordinates"):
        scattered_nodes(x)


def test_support_too_small_names_point_and_remedy():
    nodes = grid_nodes((5, 5), 1.0, dilation=0.9)  # a single node covers a point on a node
    rk = RKApproximation(nodes)
    with pytest.raises(InputError, match=r"point 0 at \(1, 1\).*moment matrix is singular.*1 nodes cover it.*"
                                         r"larger support"):
        rk.shape_functions([[1.0, 1.0], [1.5, 1.5]])


def test_quadratic_basis_at_d_1_5_is_singular_on_a_grid_face_point():
    nodes = grid_nodes((5, 5), 1.0, dilation=1.5)
    rk = RKApproximation(nodes, RKParameters(basis="quadratic"))
    with pytest.raises(InputError, match="quadratic basis.*d >= 2"):
        rk.shape_functions([[1.5, 1.2]])


def test_point_outside_every_support_is_named():
    rk = RKApproximation(grid_nodes((4, 4), 1.0))
    with pytest.raises(InputError, match=r"point 2 at \(10, 10\) lies outside every nodal support"):
        rk.shape_functions([[1.0, 1.0], [2.0, 2.0], [10.0, 10.0]])


def test_nan_point_is_named():
    rk = RKApproximation(grid_nodes((4, 4), 1.0))
    with pytest.raises(InputError, match="point 1 has a non-finite coordinate"):
        rk.shape_functions([[1.0, 1.0], [np.nan, 2.0]])


def test_bad_parameters_are_rejected():
    with pytest.raises(InputError, match="kernel must be one of"):
        RKApproximation(grid_nodes((4, 4), 1.0), RKParameters(kernel="gauss"))
    with pytest.raises(InputError, match="dilation"):
        grid_nodes((4, 4), 1.0, dilation=-1)
    with pytest.raises(InputError, match="k .* must be smaller"):
        scattered_nodes(np.random.default_rng(0).uniform(size=(5, 2)), k=5)
    with pytest.raises(myoscale.InputError, match="z must be >= 0"):
        kernel([-0.1])
