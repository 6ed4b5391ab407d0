"""Monte-Carlo tree growth (SPEC.md §2.2): TREEGEN-1, the PCG64 port against
numpy bit for bit, and the node-for-node match with the plain-NumPy reference."""
import numpy as np
import pytest

from myoscale import _core
from myoscale.excitation import cable_tree as ct

from _treegen_reference import grow_reference

ROOT, DIRECTION = (2.5, 2.5, -0.5), (0.0, 0.0, 1.0)


def _targets(seed, n=80, side=5.0):
    return np.random.default_rng(100 + seed).uniform(0.0, side, (n, 3))


def _state(rng):
    s = rng.bit_generator.state
    return (s["state"]["state"], s["state"]["inc"], bool(s["has_uint32"]), int(s["uinteger"]))


def test_pcg64_port_matches_numpy_bit_for_bit():
    for seed in (0, 1, 12345):
        rng = np.random.default_rng(seed)
        p = _core.Pcg64(_state(rng))
        for k in range(300):
            n = 2 + (k * 7919) % 150000  # both sides of numpy's 10000 branch point
            assert p.choice2(n) == tuple(int(i) for i in rng.choice(n, 2, replace=False))
            assert (p.uniform(-0.26, 0.26), p.uniform(-0.26, 0.26)) == tuple(rng.uniform(-0.26, 0.26, 2))
        assert p.next64() == int(rng.bit_generator.random_raw())
        assert p.state() == _state(rng)


def _check_tree(tree, n_targets, n_end=1):
    N = len(tree)
    parent = tree.parent
    assert (parent == -1).sum() == 1 and parent[tree.root] == -1
    assert (parent >= 0).sum() == N - 1  # |E| = |V| - 1
    # connected: every node reaches the root through parents
    depth = np.zeros(N, dtype=int)
    for i in range(N):
        j, d = i, 0
        while parent[j] >= 0 and d <= N:
            j, d = parent[j], d + 1
        assert j == tree.root
        depth[i] = d
    served = np.concatenate(ct.served_points(tree))
    assert np.array_equal(np.sort(served), np.arange(n_targets))  # every point served exactly once
    assert all(len(s) <= n_end for s in ct.served_points(tree))
    # leaves are exactly the endings
    has_child = np.zeros(N, bool)
    has_child[parent[parent >= 0]] = True
    assert np.array_equal(np.flatnonzero(~has_child), tree.endings)


@pytest.mark.parametrize("n_end", [1, 5])
def test_TREEGEN_1_tree_property_and_every_point_served_once(n_end):
    P = _targets(0, n=200)
    t = ct.grow_tree(P, seed=3, root=ROOT, direction=DIRECTION, n_end=n_end)
    _check_tree(t, len(P), n_end)
    # segments of length <= l, path lengths accumulate them
    seg = np.linalg.norm(t.points[1:] - t.points[t.parent[1:]], axis=1)
    assert np.all(seg <= 1.0 + 1e-12) and np.all(seg > 0)
    np.testing.assert_allclose(t.path_length[1:], t.path_length[t.parent[1:]] + seg, rtol=1e-12)


def test_TREEGEN_1_same_seed_same_tree_other_seed_other_tree():
    P = _targets(1, n=200)
    a = ct.grow_tree(P, seed=7, root=ROOT, direction=DIRECTION)
    b = ct.grow_tree(P, seed=7, root=ROOT, direction=DIRECTION)
    c = ct.grow_tree(P, seed=8, root=ROOT, direction=DIRECTION)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.parent, b.parent)
    assert np.array_equal(a.served, b.served)
    assert not (a.points.shape == c.points.shape and np.array_equal(a.points, c.points))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_TREEGEN_1_node_for_node_against_numpy_reference(seed):
    P = _targets(seed)
    nodes, parent, endings = grow_reference(P, seed, ROOT, DIRECTION, ell=1.0)
    t = ct.grow_tree(P, seed=seed, root=ROOT, direction=DIRECTION, segment_length=1.0)
    assert np.array_equal(t.parent, parent)
    np.testing.assert_allclose(t.points, nodes, rtol=0, atol=1e-12)
    assert t.endings.tolist() == [e for e, _ in endings]
    for got, (_, want) in zip(ct.served_points(t), endings):
        assert np.array_equal(got, want)


def test_growth_scales_to_1e4_targets_in_seconds():
    import time
    P = np.random.default_rng(5).uniform(0.0, 10.0, (10_000, 3))
    t0 = time.perf_counter()
    t = ct.grow_tree(P, seed=0, root=(5, 5, -1), direction=(0, 0, 1), segment_length=0.5)
    elapsed = time.perf_counter() - t0
    _check_tree(t, len(P))
    assert elapsed < 10.0  # ~0.3 s measured; all-pairs would be minutes


def test_grown_tree_conducts_and_fires_the_endings_it_reaches():
    # Long segments (l = 5 in a 30-box): the wave from the root reaches most endings;
    # it fails at some junctions (equal radii: the daughters load the junction), so
    # not all. Every reached ending gives exactly one NMJ event at its arrival time.
    P = np.random.default_rng(102).uniform(0.0, 30.0, (40, 3))
    t = ct.grow_tree(P, seed=2, root=(15.0, 15.0, -0.5), direction=DIRECTION, segment_length=5.0)
    g = ct.resample(t, 0.1)
    r = ct.solve_tree(g, "S1", dt=min(0.004, 0.9 * ct.stability_bound(g, "S1")["dt"]), t_end=80.0)
    fired = np.isfinite(r.arrival[g.endings])
    assert 10 <= fired.sum() < len(fired)  # 25 of 40 measured
    assert sorted(r.nmj_ending.tolist()) == np.flatnonzero(fired).tolist()
    np.testing.assert_array_equal(r.nmj_time[np.argsort(r.nmj_ending)], r.arrival[g.endings][fired])


def test_growth_is_interruptible():
    from _interrupt import check_interrupts

    check_interrupts("""
    import numpy as np
    from myoscale.excitation import cable_tree as ct
    P = np.random.default_rng(5).uniform(0.0, 20.0, (400_000, 3))
    ct.grow_tree(P, seed=0, root=(10, 10, -1), direction=(0, 0, 1))
    """)
