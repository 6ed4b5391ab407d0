"""Plain-NumPy reference implementation of SPEC.md §2.2 (Monte-Carlo tree growth).

Written from the SPEC text alone, for comparison with the C++ port node for
node (test_treegen.py). All-pairs distance test (no spatial index): for small
target sets only. Choices the SPEC leaves open are made as cable_tree.hpp
documents them (a centroid on the tip grows along the parent direction with
length l; the straight fallback segment is tip + min(l, |g - tip|) u).
"""
from __future__ import annotations

from collections import deque

import numpy as np


def _cross(a, b):
    """a x b for 3-vectors (np.cross is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _triad(u):
    """e2, e3 from u as in SPEC §1.5: e2 = unit(u x axis least aligned with u), e3 = u x e2."""
    k = int(np.argmin(np.abs(u)))
    axis = np.zeros(3)
    axis[k] = 1.0
    e2 = _cross(u, axis)
    e2 = e2 / np.linalg.norm(e2)
    return e2, _cross(u, e2)


def _rotate(v, k, a):
    """Rodrigues rotation of v about the unit axis k by angle a."""
    return v * np.cos(a) + _cross(k, v) * np.sin(a) + k * np.dot(k, v) * (1.0 - np.cos(a))


def _clip(w, p, theta):
    c = np.dot(w, p)
    if c >= np.cos(theta):
        return w
    q = w - c * p
    nq = np.linalg.norm(q)
    q = _triad(p)[0] if nq < 1e-12 else q / nq
    return np.cos(theta) * p + np.sin(theta) * q


def _segment_distances(p1, q1, P2, Q2):
    """Minimum distances between the segment [p1, q1] and each [P2[i], Q2[i]] (vectorised)."""
    d1 = q1 - p1
    d2 = Q2 - P2
    r = p1 - P2
    a = d1 @ d1
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = r @ d1
    b = d2 @ d1
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 0, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        lo, hi = t < 0, t > 1
        s = np.where(lo, np.clip(-c / a, 0, 1), np.where(hi, np.clip((b - c) / a, 0, 1), s))
        t = np.clip(t, 0.0, 1.0)
    diff = (p1 + s[:, None] * d1) - (P2 + t[:, None] * d2)
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def _two_means(X, rng, max_lloyd):
    """Labels (0/1) of the 2-means split of X, or None if a cluster is empty."""
    i0, i1 = rng.choice(len(X), 2, replace=False)
    c0, c1 = X[i0].copy(), X[i1].copy()
    labels = None
    for _ in range(max_lloyd):
        d0 = ((X - c0) ** 2).sum(axis=1)
        d1 = ((X - c1) ** 2).sum(axis=1)
        new = (d1 < d0).astype(np.int8)  # ties go to the first centre
        if labels is not None and np.array_equal(new, labels):
            break
        labels = new
        if labels.all() or not labels.any():
            break
        c0 = X[labels == 0].mean(axis=0)
        c1 = X[labels == 1].mean(axis=0)
    if labels.all() or not labels.any():
        return None
    return labels


def grow_reference(P, seed, root, direction, ell=1.0, theta_max=60.0, n_end=1, max_retries=10, max_lloyd=100):
    """(nodes (N, 3), parent (N,), endings list of (node, served indices)) by §2.2."""
    P = np.asarray(P, dtype=float)
    rng = np.random.default_rng(seed)
    theta = np.radians(theta_max)
    cap = 2 * len(P) + 1  # a binary tree serving len(P) points has at most this many nodes
    nodes = np.zeros((cap, 3))
    dirs = np.zeros((cap, 3))
    parent = np.full(cap, -1, dtype=np.int64)
    nodes[0] = root
    d = np.asarray(direction, float)
    dirs[0] = d / np.linalg.norm(d)
    count = 1
    endings = []
    queue = deque([(0, np.arange(len(P)))])
    while queue:
        tip, T = queue.popleft()
        if len(T) <= n_end:
            endings.append((tip, T))
            continue
        X = P[T]
        labels = _two_means(X, rng, max_lloyd)
        if labels is None:  # empty-cluster rule
            spread = X.max(axis=0) - X.min(axis=0)
            k = int(np.argmax(spread))
            if not spread[k] > 0:
                endings.append((tip, T))
                continue
            order = np.argsort(X[:, k], kind="stable")
            half = (len(T) + 1) // 2
            A, B = np.sort(T[order[:half]]), np.sort(T[order[half:]])
        else:
            A, B = T[labels == 0], T[labels == 1]
        if B[0] < A[0]:
            A, B = B, A
        tp, pd = nodes[tip], dirs[tip]
        for C in (A, B):
            g = P[C].mean(axis=0)
            dist = np.linalg.norm(g - tp)
            if dist > 0:
                u, L = (g - tp) / dist, min(ell, dist)
            else:
                u, L = pd, ell
            e2, e3 = _triad(u)
            # existing segments except those with the tip as an end point
            ids = np.arange(1, count)
            seg_child = ids[(ids != tip) & (parent[1:count] != tip)]
            A2, B2 = nodes[parent[seg_child]], nodes[seg_child]
            accepted = False
            for _ in range(max_retries + 1):
                a = rng.uniform(-theta / 4, theta / 4, 2)
                w = _clip(_rotate(_rotate(u, e2, a[0]), e3, a[1]), pd, theta)
                end = tp + L * w
                if not seg_child.size or not (_segment_distances(tp, end, A2, B2) < ell / 4).any():
                    accepted = True
                    break
            if not accepted:
                w, end = u, tp + L * u
            nodes[count], dirs[count], parent[count] = end, w, tip
            queue.append((count, C))
            count += 1
    endings.sort(key=lambda e: e[0])
    return nodes[:count], parent[:count], endings
