"""Huxley cross-bridge solvers (SPEC.md §5.2).

* huxley_cl_vs_ftfs: wall time to reach the steady state (t = 0.2 at v = 10)
  at equal accuracy (max |n - n_s|): the characteristic line at dt = 0.001
  (feet spacing 0.02) sets the target; FTFS gets the coarsest dx = 1/k that
  reaches it, stepped at 0.95 of its stability bound. Ratio > 1 = the
  characteristic line is cheaper (the dissertation's claim).
* huxley_cpp_vs_numpy: the FTFS and characteristic-line kernels against NumPy
  implementations of the same algorithms (vectorised over x, one Python loop
  over steps, preallocated), same diagnostics per level, same run.
"""
from __future__ import annotations

import numpy as np

from myoscale import crossbridge as cb

from ._common import best_time

V, T = 10.0, 0.2


def _max_error(run) -> float:
    return float(np.abs(run.n - cb.steady_state(run.x, V)).max())


def _ftfs_dt(dx: float) -> float:
    return 0.95 * cb.ftfs_stability_bound(dx, V)


def cl_vs_ftfs(quick: bool) -> dict:
    cl_dt, cl_dx = (0.002, 0.04) if quick else (0.001, 0.02)
    cl = cb.solve_characteristic(V, cl_dt, T, dx=cl_dx)
    target = _max_error(cl)
    # Coarsest FTFS grid dx = 1/k (x = 0, r and +-5 stay nodes) reaching the target.
    chosen = None
    for k in range(25, 2001, 5):
        dx = 1.0 / k
        run = cb.solve_ftfs(V, _ftfs_dt(dx), T, dx=dx)
        if _max_error(run) <= target:
            chosen = (dx, run)
            break
    if chosen is None:
        raise RuntimeError("no FTFS grid reached the characteristic-line accuracy")
    dx, ftfs = chosen
    repeat = 3 if quick else 7
    t_cl = best_time(lambda: cb.solve_characteristic(V, cl_dt, T, dx=cl_dx), repeat)
    t_ftfs = best_time(lambda: cb.solve_ftfs(V, _ftfs_dt(dx), T, dx=dx), repeat)
    n_feet = int(round((10.0 + V * T) / cl_dx))
    return {
        "figures": {
            "target_max_error": target,
            "cl_dt": cl_dt, "cl_feet_spacing": cl_dx, "cl_steps": cl.steps_done, "cl_feet": n_feet,
            "cl_max_error": target, "cl_wall_s": t_cl,
            "ftfs_dx": dx, "ftfs_dt": _ftfs_dt(dx), "ftfs_steps": ftfs.steps_done, "ftfs_nodes": ftfs.x.size,
            "ftfs_max_error": _max_error(ftfs), "ftfs_wall_s": t_ftfs,
            "cl_point_updates": cl.steps_done * n_feet,
            "ftfs_point_updates": ftfs.steps_done * ftfs.x.size,
        },
        "ratios": {"ftfs_time_over_cl_time_equal_accuracy": t_ftfs / t_cl},
        "notes": ("equal max|n - n_s| at t = 0.2, v = 10; FTFS needs a finer dx (error ~ dx, first-order "
                  "upwind) and then a smaller dt (bound 2/(2v/dx + 85)), the characteristic line only dt. "
                  "Memory: FTFS 56 B/node (n, n_new, F, G, 3 moment weights), CL 32 B/foot (x0, Z, Z_new, "
                  "position), plus 64 B per time level of history in both."),
    }


def _numpy_ftfs(x, F, G, v, dt, dx, steps):
    """Same algorithm as the C++ kernel (eq 4.5, v > 0), same per-level diagnostics."""
    M = x.size
    w0 = np.full(M, dx)
    w0[[0, -1]] = 0.5 * dx
    w1, w2 = w0 * x, w0 * x * x
    b = F + G
    n = np.zeros(M)
    new = np.empty(M)
    tmp = np.empty(M - 1)
    nu = v * dt / dx
    hist = np.empty((steps + 1, 5))
    hist[0] = 0.0
    for j in range(steps):
        np.subtract(n[1:], n[:-1], out=tmp)
        tmp *= nu
        np.multiply(b, n, out=new)
        np.subtract(F, new, out=new)
        new *= dt
        new += n
        new[:-1] += tmp
        new[-1] = 0.0
        n, new = new, n
        hist[j + 1] = (np.abs(n).max(), n.max(), w0 @ n, w1 @ n, w2 @ n)
    return n, hist


def _numpy_cl(x0, v, dt, steps, x_min, x_max, params):
    """Same algorithm as the C++ characteristic-line kernel (constant v, alpha = p = 1,
    f' = g' = 0, linear g3 form): per level the feet inside the domain are split
    into the rate regions x < 0, [0, r], x > r (contiguous, positions increase),
    each with an affine source a - b Z; outside the domain Z is 0 or frozen."""
    p = params
    Z = np.zeros_like(x0)
    new = np.empty_like(x0)
    for j in range(steps):
        y = x0 - v * (j * dt)
        lo, z0 = np.searchsorted(y, [x_min, 0.0], side="left")   # first y >= x_min, first y >= 0
        zr, hi = np.searchsorted(y, [p.r, x_max], side="right")  # first y > r, first y > x_max
        new[:] = Z
        s = slice(lo, z0)
        new[s] = Z[s] + dt * (0.0 - p.g2 * Z[s])
        s = slice(z0, zr)
        new[s] = Z[s] + dt * (p.f1 / p.r * y[s] - ((p.f1 + p.g1) / p.r * y[s]) * Z[s])
        s = slice(zr, hi)
        new[s] = Z[s] + dt * (0.0 - (-p.g3 + (p.g1 + p.g3) / p.r * y[s]) * Z[s])
        Z, new = new, Z
    return Z


def cpp_vs_numpy(quick: bool) -> dict:
    params = cb.huxley_parameters()
    dx = 0.005 if quick else 0.001
    dt = _ftfs_dt(dx)
    steps = cb.step_count(T, dt)
    run = cb.solve_ftfs(V, dt, T, dx=dx)
    x = run.x
    f, g = cb.rates(x)
    n_np, hist = _numpy_ftfs(x, f, g, V, dt, dx, steps)
    ftfs_diff = float(np.abs(n_np - run.n).max())
    q1_diff = float(abs(hist[-1, 3] - run.q1[-1]))
    repeat = 3 if quick else 5
    t_cpp = best_time(lambda: cb.solve_ftfs(V, dt, T, dx=dx), repeat)
    t_np = best_time(lambda: _numpy_ftfs(x, f, g, V, dt, dx, steps), repeat)

    cl_dx = 0.02 if quick else 0.005
    cl_dt = 0.001 if quick else 0.00025
    cl_steps = cb.step_count(T, cl_dt)
    cl = cb.solve_characteristic(V, cl_dt, T, dx=cl_dx)
    n_feet = int(np.floor((10.0 + V * cl_steps * cl_dt) / cl_dx - 0.25)) + 1
    x0 = -5.0 + (np.arange(n_feet) + 0.25) * cl_dx
    Z = _numpy_cl(x0, V, cl_dt, cl_steps, -5.0, 5.0, params)
    pos = x0 - V * (cl_steps * cl_dt)
    inside = (pos >= -5.0) & (pos <= 5.0)
    cl_diff = float(np.abs(Z[inside] - cl.n).max())
    t_cl_cpp = best_time(lambda: cb.solve_characteristic(V, cl_dt, T, dx=cl_dx), repeat)
    t_cl_np = best_time(lambda: _numpy_cl(x0, V, cl_dt, cl_steps, -5.0, 5.0, params), repeat)
    if max(ftfs_diff, cl_diff) > 1e-12:
        raise RuntimeError(f"C++ and NumPy disagree: FTFS {ftfs_diff}, CL {cl_diff}")
    return {
        "figures": {
            "ftfs_nodes": x.size, "ftfs_steps": steps, "ftfs_cpp_s": t_cpp, "ftfs_numpy_s": t_np,
            "ftfs_cpp_ns_per_node_step": 1e9 * t_cpp / (x.size * steps),
            "ftfs_max_abs_diff": ftfs_diff, "ftfs_q1_diff": q1_diff,
            "cl_feet": n_feet, "cl_steps": cl_steps, "cl_cpp_s": t_cl_cpp, "cl_numpy_s": t_cl_np,
            "cl_max_abs_diff": cl_diff,
        },
        "ratios": {"ftfs_cpp_vs_numpy": t_np / t_cpp, "cl_cpp_vs_numpy": t_cl_np / t_cl_cpp},
        "notes": ("one thread; NumPy FTFS preallocated, in-place, same per-level diagnostics (max|n|, max n, "
                  "Q0-Q2 by trapezoid); NumPy CL splits the feet into rate-"
                  "region slices (vectorised over feet) and, unlike the C++ kernel, skips the per-level diagnostics, so the CL ratio is conservative. FTFS state 56 B/node, CL 32 B/foot."),
    }


BENCHMARKS = {"huxley_cl_vs_ftfs": cl_vs_ftfs, "huxley_cpp_vs_numpy": cpp_vs_numpy}
