"""VoxelModel (issue #13, SPEC.md §7.3, §9.1): SCNI-1 on the masked box cells of an
irregular mask, pattern-cached shape functions and gradients against the per-node
path, boundary sets, and uniaxial stretch through MechanicsModel against the grid path."""
import numpy as np
import pytest

import myoscale
from myoscale import InputError, MemoryBudgetError
from myoscale import meshfree as mf
from myoscale.mechanics import MechanicsModel, NewtonOptions, prescribed, roller
from myoscale.model import VoxelModel

from test_meshfree_scni import TOL, scni1_errors

SPACING = (0.3, 0.2, 0.25)


def l_mask_with_cavity(shape=(7, 6, 5)):
    """An L-shaped prism (the corner x >= 4, y >= 3 removed) with a closed one-voxel cavity."""
    m = np.ones(shape, dtype=bool)
    m[4:, 3:, :] = False
    m[2, 2, 2] = False
    return m


def test_SCNI_1_voxel_cells_on_an_irregular_mask():
    m = l_mask_with_cavity()
    nodes = mf.voxel_nodes(m, SPACING, origin=(1.0, -2.0, 0.5), dilation=2.0)
    cells = mf.voxel_cells(nodes)
    # the voxel boxes clipped to the image's box of voxel centres, minus the corner and the cavity
    volume = 1.8 * 1.0 * 1.0 - (2.8 - 2.05) * 0.5 * 1.0 - 0.3 * 0.2 * 0.25
    for kernel in ("cubic", "quintic"):
        rk = mf.RKApproximation(nodes, mf.RKParameters(kernel=kernel))
        err = scni1_errors(rk, cells, volume)
        assert max(err.values()) < TOL, err


def test_voxel_cells_of_a_full_mask_are_the_box_cells():
    full = mf.voxel_nodes(np.ones((5, 4, 3), dtype=bool), SPACING)
    a, b = mf.voxel_cells(full, n_gauss=3), mf.box_cells(mf.grid_nodes((5, 4, 3), SPACING), n_gauss=3)
    for name in ("points", "normals", "weights", "owner", "neighbour", "volumes"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_voxel_cells_boundary_faces_face_the_voxels_outside_the_mask():
    m = l_mask_with_cavity()
    cells = mf.voxel_cells(mf.voxel_nodes(m, SPACING))
    b = cells.neighbour < 0
    idx = np.argwhere(m)
    across = idx[cells.owner[b]] + np.rint(cells.normals[b]).astype(int)
    inside = np.all((across >= 0) & (across < m.shape), axis=1)
    assert not m[tuple(across[inside].T)].any()  # never toward a node voxel
    # the cavity's six faces, 4 Gauss points each, are boundary faces of its neighbours
    cav = np.all(across == (2, 2, 2), axis=1)
    assert cav.sum() == 6 * 4
    inner = ~b
    assert np.all(np.abs(idx[cells.owner[inner]] - idx[cells.neighbour[inner]]).sum(axis=1) == 1)


@pytest.mark.parametrize("basis", ["linear", "quadratic"])
def test_pattern_cached_shape_functions_equal_the_per_node_ones_to_1e_13(basis):
    m = l_mask_with_cavity((8, 7, 6))
    d = 2.0 if basis == "linear" else 3.0
    nodes = mf.voxel_nodes(m, SPACING, dilation=d)
    rk = mf.RKApproximation(nodes, mf.RKParameters(basis=basis))
    cells = mf.voxel_cells(nodes)
    fast, slow = mf.smoothed_gradients(rk, cells), mf.smoothed_gradients(rk, cells, patterns=False)
    assert slow.patterns is None and 0 < fast.patterns <= nodes.n_nodes
    if basis == "linear":  # (d = 3 sees +-3 voxels: on this small mask every node is its own pattern)
        assert fast.patterns < nodes.n_nodes
    scale = max(abs(g).max() for g in slow.grad)
    assert max(abs(f - s).max() for f, s in zip(fast.grad, slow.grad)) <= 1e-13 * scale
    sf, ref = rk.node_shape_functions(), rk.shape_functions(nodes.nodes)
    assert 0 < sf.patterns <= fast.patterns
    assert abs(sf.psi - ref.psi).max() <= 1e-13
    scale = max(abs(g).max() for g in ref.grad)
    assert max(abs(a - b).max() for a, b in zip(sf.grad, ref.grad)) <= 1e-13 * scale


def test_pattern_paths_hand_final_form_int32_indices_to_python():
    """The pattern paths' CSR crosses the binding like the shape-function evaluation's
    (CsrPlanes): int32 column indices, int64 row pointers, one float64 array per component."""
    m = l_mask_with_cavity()
    nodes = mf.voxel_nodes(m, SPACING, dilation=2.0)
    rk = mf.RKApproximation(nodes, mf.RKParameters())
    vox = nodes.voxels
    args = (vox.mask.view(np.uint8), list(vox.spacing), list(vox.origin))
    for name, call, width in (("shape functions", rk._core.voxel_node_shape_functions(*args, 1), 4),
                              ("gradients", rk._core.voxel_smoothed_gradients(*args, 2, 1), 3)):
        indptr, indices, planes, count = call
        assert indices.dtype == np.int32 and indptr.dtype == np.int64, name
        assert len(planes) == width and all(p.dtype == np.float64 and p.shape == indices.shape for p in planes), name
        assert indptr[-1] == indices.size and 0 < count <= nodes.n_nodes, name
        assert indices.min() >= 0 and indices.max() < nodes.n_nodes, name


def test_a_long_block_has_few_patterns():
    vm = VoxelModel(np.ones((40, 6, 6), dtype=np.int16), 0.1, {1: "muscle"})
    # window +-2 voxels (d = 2): per direction the two edge layers, the next ones and the interior
    assert vm.patterns == 5 ** 3


def phantom():
    """Muscle (1) with an aponeurosis slab (2), a bone block (4) and background (0)."""
    lab = np.ones((6, 5, 8), dtype=np.int32)
    lab[:, 4, :] = 2
    lab[0, 0, 2:6] = 4
    lab[5, :2, :] = 0
    fib = np.zeros(lab.shape + (3,))
    fib[..., 2] = 2.0
    return lab, fib


def test_voxel_model_arrays_and_boundary_sets():
    lab, fib = phantom()
    vm = VoxelModel(lab, SPACING, {1: "muscle", 2: "aponeurosis", 4: "bone", 0: "background"}, fib,
                    origin=(0.5, 0, 0))
    n = int(np.isin(lab, (1, 2)).sum())
    assert vm.n_nodes == n and vm.nodes.shape == (n, 3)
    assert np.array_equal(vm.nodes, 0.5 * np.eye(3)[0] + vm.voxel_index * SPACING)
    assert np.array_equal(vm.labels, lab[tuple(vm.voxel_index.T)])
    assert set(vm.tissue[vm.labels == 2]) == {"aponeurosis"} and set(vm.tissue[vm.labels == 1]) == {"muscle"}
    assert np.allclose(vm.fibres, [0, 0, 1])
    z = vm.voxel_index[:, 2]
    assert np.array_equal(vm.boundary_sets["top"], np.flatnonzero(z == 7))
    assert np.array_equal(vm.boundary_sets["bottom"], np.flatnonzero(z == 0))
    # nodes with a bone voxel among their 6 face neighbours (SPEC.md §9.1)
    bone = np.argwhere(lab == 4)
    near = {tuple(b + o) for b in bone for o in np.vstack([np.eye(3, dtype=int), -np.eye(3, dtype=int)])}
    expect = [i for i, c in enumerate(map(tuple, vm.voxel_index)) if c in near]
    assert vm.boundary_sets["bone"].tolist() == expect
    # the aponeurosis surface: its nodes at the image edge y = 4 and toward the background voxels
    apo = vm.boundary_sets["surface:aponeurosis"]
    assert set(vm.labels[apo]) == {2} and apo.size == (vm.labels == 2).sum()
    assert set(vm.boundary_sets) >= {"top", "bottom", "bone", "surface", "surface:muscle", "surface:aponeurosis"}


def test_where_selects_the_set_and_its_faces():
    lab, _ = phantom()
    vm = VoxelModel(lab, SPACING, {1: "muscle", 2: "aponeurosis", 4: "bone"})
    c = vm.cells
    b = c.neighbour < 0
    for name, normal in (("top", [0, 0, 1]), ("bottom", [0, 0, -1])):
        w = vm.where(name)
        assert np.array_equal(np.flatnonzero(w(vm.nodes)), vm.boundary_sets[name])
        on = w(c.points[b])
        assert on.any() and np.all(c.normals[b][on] == normal)
        # the clipped x-y section of the slice: 1.5 x 0.8 minus the two background voxels (5, 0..1)
        assert c.weights[b][on].sum() == pytest.approx(1.5 * 0.8 - 0.15 * 0.3, rel=1e-13)
    full = VoxelModel(np.ones((4, 3, 5), dtype=np.int8), SPACING, {1: "muscle"})
    w = full.where("bottom")
    assert full.cells.weights[full.cells.neighbour < 0][w(full.cells.points[full.cells.neighbour < 0])].sum() == \
        pytest.approx(0.9 * 0.4)
    # the bone set's faces are the faces toward bone voxels, and all of them
    bone = vm.where("bone")(c.points[b])
    across = vm.voxel_index[c.owner[b]] + np.rint(c.normals[b]).astype(int)
    inside = np.all((across >= 0) & (across < lab.shape), axis=1)
    toward_bone = np.zeros(b.sum(), dtype=bool)
    toward_bone[inside] = lab[tuple(across[inside].T)] == 4
    assert np.array_equal(bone, toward_bone) and bone.sum() == 4 * (4 + 4 + 2)  # +x, +y, +-z faces, 4 Gauss points each
    with pytest.raises(InputError, match="boundary set 'left'"):
        vm.where("left")


def _stretch(Lz, eps):
    on = lambda axis, value: (lambda x: np.abs(x[:, axis] - value) < 1e-9)  # noqa: E731
    return [roller(on(0, 0.0), "x", "x0"), roller(on(1, 0.0), "y", "y0"), roller(on(2, 0.0), "z", "z0"),
            prescribed(on(2, Lz), [0, 0, eps * Lz], "z", "top")]


SHAPE = (5, 4, 7)
LZ = (SHAPE[2] - 1) * SPACING[2]


@pytest.fixture(scope="module")
def grid_stretch():
    grid = MechanicsModel(mf.grid_nodes(SHAPE, SPACING, dilation=2.0), "neo_hookean")
    return grid.solve(_stretch(LZ, 0.1), options=NewtonOptions(load_steps=2))


def test_voxel_model_of_a_full_box_solves_like_the_grid_path(grid_stretch):
    vm = VoxelModel(np.ones(SHAPE, dtype=np.int32), SPACING, {1: "muscle"})
    res = vm.mechanics("neo_hookean").solve(_stretch(LZ, 0.1), options=NewtonOptions(load_steps=2))
    assert res.converged and grid_stretch.converged
    # the same cells, the pattern-cached gradients (equal to round-off), the same penalty
    assert np.abs(res.u - grid_stretch.u).max() <= 1e-12
    assert res.reactions["top"][-1] == pytest.approx(grid_stretch.reactions["top"][-1], rel=1e-12)


def test_voxel_model_of_an_l_prism_in_uniaxial_stretch_matches_the_grid_box(grid_stretch):
    """Uniaxial stress along the prism axis is homogeneous for any cross-section: the
    L-shaped prism's nominal stress and lateral stretch coincide with the full box's
    (up to the penalty ends, measured 9e-5 and 4e-6)."""
    lab = np.ones(SHAPE, dtype=np.int32)
    lab[3:, 2:, :] = 0
    vm = VoxelModel(lab, SPACING, {1: "muscle"})
    res = vm.mechanics("neo_hookean").solve(_stretch(LZ, 0.1), options=NewtonOptions(load_steps=2))
    assert res.converged, res.message
    b = vm.cells.neighbour < 0
    area_l = vm.cells.weights[b][vm.where("bottom")(vm.cells.points[b])].sum()
    assert area_l == pytest.approx(1.2 * 0.6 - 0.45 * 0.3, rel=1e-13)  # the clipped L cross-section
    stress_l = res.reactions["top"][-1, 2] / area_l
    stress_box = grid_stretch.reactions["top"][-1, 2] / (1.2 * 0.6)
    assert stress_l == pytest.approx(stress_box, rel=3e-4)
    f_l, f_box = res.deformation_gradients(), grid_stretch.deformation_gradients()
    for i in (0, 1, 2):
        assert f_l[:, i, i].mean() == pytest.approx(f_box[:, i, i].mean(), rel=3e-5)


def test_from_image_with_a_duck_typed_volume_and_table():
    lab, fib = phantom()

    class Volume:
        data, spacing = lab, np.array(SPACING)

    class Table:  # the myoscale.imaging.TissueTable interface VoxelModel uses
        def check(self, volume):
            return volume.data

        def node_tissues(self):
            return {1: "muscle", 2: "aponeurosis"}

        def as_dict(self):
            return {0: ("background", None), 1: ("muscle", "neo_hookean"), 2: ("aponeurosis", "ct_medium"),
                    4: ("bone", None)}

        def materials(self):
            return {1: "neo_hookean", 2: "ct_medium"}

    vm = VoxelModel.from_image(Volume(), Table(), fib)
    assert vm.boundary_sets["bone"].size > 0 and vm.materials == {1: "neo_hookean", 2: "ct_medium"}
    mm = vm.mechanics()
    assert mm.n_nodes == vm.n_nodes
    plain = VoxelModel.from_image(Volume(), {1: "muscle", 2: "aponeurosis", 4: "bone"})
    assert np.array_equal(plain.nodes, vm.nodes)
    with pytest.raises(InputError, match="materials"):
        plain.mechanics()


def test_spec_conditions_fix_the_ends_and_hold_bone_neighbours_in_plane():
    lab, _ = phantom()
    vm = VoxelModel(lab, SPACING, {1: "muscle", 2: "aponeurosis", 4: "bone"})
    conds = vm.spec_conditions()
    assert [c.name for c in conds] == ["top", "bottom", "bone"]
    assert conds[0].components == (0, 1, 2) and conds[2].components == (0, 1)


def test_memory_budget_is_checked_before_building():
    lab = np.ones((40, 40, 40), dtype=np.int8)
    myoscale.set_memory_budget(10 ** 6)
    try:
        with pytest.raises(MemoryBudgetError, match="voxel model of 64000 nodes"):
            VoxelModel(lab, 0.1, {1: "muscle"})
    finally:
        myoscale.set_memory_budget(None)


def test_labels_above_the_volume_dtype_and_empty_sets():
    lab = np.ones((4, 3, 3), dtype=np.uint8)
    vm = VoxelModel(lab, 0.1, {1: "muscle", 300: "fat", 301: "bone"})  # 300 does not wrap to 44 in uint8
    assert vm.n_nodes == lab.size and set(vm.tissue) == {"muscle"}
    assert vm.boundary_sets["bone"].size == 0 and not vm.where("bone")(vm.nodes).any()
    assert [c.name for c in vm.spec_conditions()] == ["top", "bottom"]


def test_ctrl_c_stops_the_pattern_cached_gradients():
    from _interrupt import check_interrupts

    # d = 5.5, 5 x 5 Gauss points on 24^3 voxels: ~9 s of pattern-cached gradients uninterrupted on an
    # idle machine (d = 4 on 18^3 took 2 s there: done before the signal); the interrupt comes after
    # the imports and the model's construction (~1.3 s idle)
    check_interrupts("""
    import numpy as np
    from myoscale.model import VoxelModel
    vm = VoxelModel(np.ones((24, 24, 24), dtype=np.int8), 0.1, {1: "muscle"}, dilation=5.5, n_gauss=5, threads=1)
    vm.gradients
    """, start_delay=3.0)


# -- node tissues on the image's box: the warning and pad= (issue #13) ----------------------
def _block_touching_minus_x_and_z():
    """Labels 1 (muscle) and 2 (tendon) in a 6 x 5 x 4 image: muscle on the -x side (4 x 2 voxels)
    and the whole z range (both z sides), tendon on +z only within x 2..3; background elsewhere."""
    lab = np.zeros((6, 5, 4), dtype=np.int16)
    lab[0:4, 1:3, :] = 1
    lab[2:4, 1:3, 3] = 2
    return lab


def test_a_node_tissue_on_the_image_box_warns_naming_tissue_sides_and_voxels():
    lab = _block_touching_minus_x_and_z()
    with pytest.warns(UserWarning) as rec:
        VoxelModel(lab, SPACING, {1: "muscle", 2: "tendon"})
    msg = str(rec[0].message)
    assert "tissue 'muscle' on sides -x (8 voxels), -z (8 voxels), +z (4 voxels)" in msg, msg
    assert "tissue 'tendon' on sides +z (4 voxels)" in msg, msg
    assert "pad=True" in msg
    inner = np.pad(lab[:4], ((1, 2), (0, 0), (0, 0)))[:, :, 1:3]  # away from every side but z
    inner = np.pad(inner, ((0, 0), (0, 0), (1, 1)))
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        VoxelModel(inner, SPACING, {1: "muscle", 2: "tendon"})  # touches nothing: no warning
        VoxelModel(lab, SPACING, {1: "muscle", 2: "tendon"}, pad=False)  # the box chosen: no warning


def test_pad_gives_full_voxel_cells_with_the_nodes_unchanged():
    lab = _block_touching_minus_x_and_z()
    tissues = {1: "muscle", 2: "tendon"}
    clipped = VoxelModel(lab, SPACING, tissues, origin=(1.0, -2.0, 0.5), pad=False)
    padded = VoxelModel(lab, SPACING, tissues, origin=(1.0, -2.0, 0.5), pad=True)
    # origin - s + (i + 1) s: the same coordinates up to the last bit
    np.testing.assert_allclose(padded.nodes, clipped.nodes, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(padded.labels, clipped.labels)
    assert padded.padding.tolist() == [[1, 0], [0, 0], [1, 1]]
    assert padded.shape == (7, 5, 6) and padded.origin == pytest.approx((0.7, -2.0, 0.25), abs=1e-15)
    np.testing.assert_array_equal(padded.voxel_index - padded.padding[:, 0], np.argwhere(lab > 0))
    voxel = float(np.prod(SPACING))
    n = int((lab > 0).sum())
    assert padded.cells.volumes == pytest.approx(np.full(n, voxel), rel=1e-14)
    # clipped: half cells on the -x layer and on both z end layers: (1/2 + 3) x 2 x (1/2 + 2 + 1/2) voxels
    assert clipped.cells.volumes.sum() == pytest.approx(voxel * 3.5 * 2 * 3.0, rel=1e-14)
    # SCNI-1 on the padded model's full voxel cells (the mask's own volume)
    err = scni1_errors(padded.rk, padded.cells, n * voxel)
    assert max(err.values()) < TOL, err
    # the boundary sets are found on the padded image: same nodes
    for name in ("top", "bottom", "surface", "surface:muscle", "surface:tendon"):
        np.testing.assert_array_equal(padded.boundary_sets[name], clipped.boundary_sets[name])


def test_pad_xy_equals_the_tendon_cylinder_padded_by_hand():
    """IMG-1's cylinder pads the disk by hand in x and y (its end slices stay clamped at the
    node layers): pad="xy" on the unpadded disk gives the same model."""
    from myoscale.studies.image_studies import tendon_cylinder

    sp = (0.1, 0.1, 0.2)
    by_hand = tendon_cylinder(0.3, 0.6, sp).astype(np.int8)
    bare = by_hand[1:-1, 1:-1, :]
    a = VoxelModel(by_hand, sp, {1: "tendon"}, origin=(-0.1, -0.1, 0.0), pad=False)
    b = VoxelModel(bare, sp, {1: "tendon"}, pad="xy")
    assert b.padding.tolist() == [[1, 1], [1, 1], [0, 0]]
    assert b.origin == pytest.approx(a.origin, abs=1e-15)
    np.testing.assert_allclose(b.nodes, a.nodes, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.cells.volumes, a.cells.volumes, rtol=1e-14)
    for ga, gb in zip(a.gradients.grad, b.gradients.grad):
        assert abs(ga - gb).max() <= 1e-12 * abs(ga).max()
