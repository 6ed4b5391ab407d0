"""Hodgkin-Huxley cable (SPEC.md §1.2): C++ against NumPy/SciPy, same scheme, same run.

Both codes take backward-Euler steps with central differences, the
injected-current node 0 and the zero-flux node M, and iterate on the gates
(Mascagni) until max|V^{nu+1} - V^nu| < 1e-8 mV. The NumPy/SciPy reference uses
scipy.linalg.solve_banded for the tridiagonal solve and whole-array ufuncs for
the rates (one np.exp per iteration, the same shared-base trick as the C++
kernel, so the comparison is kind to NumPy). Its results are checked against
the C++ run before any time is reported.

* ``hh_cable_node_steps``: node-steps per second on a 10^4-node cable (quick: 10^3).
* ``hh_converged_time_to_solution``: the HH-1 (b) converged case, dx = 0.0025 cm,
  dt = 0.001 ms on [0, 3] cm to 12 ms (quick: the same run at dx = dt = 0.02).
"""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.linalg import solve_banded

from myoscale.excitation.hodgkin_huxley import HhParameters, gate_equilibrium, solve_cable

from ._common import best_time

_E1, _E25, _E3 = math.e, math.exp(2.5), math.exp(3.0)
STATE_BYTES_PER_NODE = 4 * 8  # V, n, m, h
WORK_BYTES_PER_NODE = 9 * 8  # sub, sup, diag, rhs, V iterate, Thomas work, three new gates


def _exprel_inverse(x: np.ndarray, ex: np.ndarray) -> np.ndarray:
    """x/(e^x - 1) with the Taylor series near x = 0 (as in the C++ kernel)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = x / (ex - 1.0)
    near = np.abs(x) < 1e-2
    if near.any():
        xs = x[near]
        x2 = xs * xs
        out[near] = 1.0 - 0.5 * xs + x2 * (1.0 / 12.0 - x2 * (1.0 / 720.0 - x2 / 30240.0))
    return out


def _rates(V: np.ndarray):
    b = np.exp(V * (-1.0 / 720.0))
    b2 = b * b
    b4 = b2 * b2
    b8 = b4 * b4
    b32 = b8 * b8
    b32 *= b32
    e80, e18, e20 = b8 * b, b32 * b8, b32 * b4
    e10 = e20 * e20
    an = 0.1 * _exprel_inverse((10.0 - V) / 10.0, _E1 * e10)
    am = _exprel_inverse((25.0 - V) / 10.0, _E25 * e10)
    bh = 1.0 / (_E3 * e10 + 1.0)
    return an, 0.125 * e80, am, 4.0 * e18, 0.07 * e20, bh


def numpy_solve_cable(p: HhParameters, length, dx, dt, t_end, Is=10.0, Ts=0.2, tol=1e-8,
                      max_iterations=100, arrival_x=()):
    """The same scheme in NumPy/SciPy: returns (final V, peak V, arrival times, iterations)."""
    M = round(length / dx)
    N = M + 1
    steps, n_stim = round(t_end / dt), round(Ts / dt)
    k = p.kappa / dx ** 2
    c_dt = p.C / dt
    source = Is / (math.pi * p.a * dx)
    ab = np.zeros((3, N))
    ab[0, 1:] = -k
    ab[0, 1] = -2.0 * k  # row 0: the ghost node doubles the coupling to node 1
    ab[2, :-1] = -k
    ab[2, N - 2] = -2.0 * k  # row M: zero-flux ghost
    V = np.zeros(N)
    n0, m0, h0 = gate_equilibrium(0.0)
    n, m, h = np.full(N, n0), np.full(N, m0), np.full(N, h0)
    a_nodes = np.array([round(x / dx) for x in arrival_x], dtype=int)
    arrival = np.full(a_nodes.size, np.nan)
    level = 50.0
    peak = 0.0
    total_iterations = 0

    def assemble(V_old, n, m, h, src):
        gna = p.g_Na * m * m * m * h
        n2 = n * n
        gk = p.g_K * n2 * n2
        diag = c_dt + 2.0 * k + p.g_L + gna + gk
        rhs = c_dt * V_old + gna * p.E_Na + gk * p.E_K + p.g_L * p.E_L
        rhs[0] += src
        return diag, rhs

    for j in range(steps):
        src = source if j < n_stim else 0.0
        diag, rhs = assemble(V, n, m, h, src)
        V_it = V
        for it in range(1, max_iterations + 1):
            ab[1] = diag
            V_new = solve_banded((1, 1), ab, rhs, overwrite_b=True, check_finite=False)
            change = np.max(np.abs(V_new - V_it))
            V_it = V_new
            an, bn, am, bm, ah, bh = _rates(V_new)
            n_new = (n + dt * an) / (1.0 + dt * (an + bn))
            m_new = (m + dt * am) / (1.0 + dt * (am + bm))
            h_new = (h + dt * ah) / (1.0 + dt * (ah + bh))
            diag, rhs = assemble(V, n_new, m_new, h_new, src)
            if change < tol:
                break
        else:
            raise RuntimeError(f"numpy reference: no convergence at step {j}")
        total_iterations += it
        prev = V[a_nodes]
        V, n, m, h = V_it, n_new, m_new, h_new
        cur = V[a_nodes]
        hit = np.isnan(arrival) & (prev < level) & (cur >= level)
        arrival[hit] = (j + (level - prev[hit]) / (cur[hit] - prev[hit])) * dt
        peak = max(peak, float(V.max()))
    return V, peak, arrival, total_iterations


def _timed(fn):
    """(result, wall seconds, CPU seconds of this process): on a shared machine
    the CPU time is the load-independent figure, the wall time what a user waits."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def _compare(cpp, ref, what):
    V_ref, peak_ref, arr_ref, _ = ref
    dV = float(np.max(np.abs(cpp.final_state.V - V_ref)))
    d_arr = float(np.nanmax(np.abs(cpp.arrival_times - arr_ref))) if arr_ref.size else 0.0
    if not (dV < 1e-6 and abs(cpp.peak_V - peak_ref) < 1e-6 and d_arr < 1e-6):
        raise AssertionError(f"{what}: C++ and NumPy disagree (max |dV| {dV}, peak {cpp.peak_V} vs {peak_ref}, "
                             f"arrivals {cpp.arrival_times} vs {arr_ref})")
    return dV


def node_steps(quick: bool) -> dict:
    """Node-steps per second on a long cable (10^4 nodes; quick 10^3)."""
    p = HhParameters()
    nodes = 1_001 if quick else 10_001
    dx, dt = 0.01, 0.01
    steps = 100 if quick else 500  # the wave starts at x = 0 and travels while the run lasts
    length, t_end = (nodes - 1) * dx, steps * dt
    args = dict(length=length, dx=dx, dt=dt, t_end=t_end)

    cpp, _, cpu_cpp = _timed(lambda: solve_cable(**args, params=p, arrival_positions=[0.0]))
    t_cpp = best_time(lambda: solve_cable(**args, params=p), repeat=3)
    ref, t_np, cpu_np = _timed(lambda: numpy_solve_cable(p, length, dx, dt, t_end, arrival_x=[0.0]))
    dV = _compare(cpp, ref, "node_steps")
    ns = nodes * steps
    iters = cpp.total_iterations
    return {
        "figures": {
            "nodes": nodes, "steps": steps, "mean_iterations_per_step": cpp.mean_iterations,
            "cpp_s": t_cpp, "numpy_s": t_np, "cpp_cpu_s": cpu_cpp, "numpy_cpu_s": cpu_np,
            "cpp_node_steps_per_s": ns / t_cpp, "numpy_node_steps_per_s": ns / t_np,
            "cpp_node_iterations_per_s": nodes * iters / t_cpp,
            "cpp_ns_per_node_iteration": t_cpp / (nodes * iters) * 1e9,
            "state_bytes_per_node": STATE_BYTES_PER_NODE, "workspace_bytes_per_node": WORK_BYTES_PER_NODE,
            "max_abs_dV_cpp_vs_numpy": dV,
        },
        "ratios": {"cpp_vs_numpy_node_steps": t_np / t_cpp, "cpp_vs_numpy_cpu_time": cpu_np / cpu_cpp},
        "notes": "backward Euler + Mascagni fixed point (tol 1e-8 mV), dx = dt = 0.01, from rest with the "
                 "HH-1 stimulus; every fixed-point iteration is one Thomas solve plus one rate/gate pass over "
                 "all nodes. NumPy/SciPy: solve_banded + ufuncs, one exp per iteration. Single thread.",
    }


def converged_time_to_solution(quick: bool) -> dict:
    """HH-1 (b): dx = 0.0025, dt = 0.001 on [0, 3] cm to 12 ms (quick: dx = dt = 0.02)."""
    p = HhParameters()
    dx, dt = (0.02, 0.02) if quick else (0.0025, 0.001)
    args = dict(length=3.0, dx=dx, dt=dt, t_end=12.0)
    xs = [1.0, 2.0]
    cpp, t_cpp, cpu_cpp = _timed(lambda: solve_cable(**args, params=p, arrival_positions=xs))
    if quick:
        t_cpp = min(t_cpp, best_time(lambda: solve_cable(**args, params=p, arrival_positions=xs), repeat=3))
    ref, t_np, cpu_np = _timed(lambda: numpy_solve_cable(p, args["length"], dx, dt, args["t_end"], arrival_x=xs))
    dV = _compare(cpp, ref, "converged")
    return {
        "figures": {
            "dx_cm": dx, "dt_ms": dt, "nodes": cpp.x.size, "steps": cpp.steps_done,
            "mean_iterations_per_step": cpp.mean_iterations,
            "cpp_s": t_cpp, "numpy_s": t_np, "cpp_cpu_s": cpu_cpp, "numpy_cpu_s": cpu_np,
            "conduction_speed_cm_per_ms": cpp.conduction_speed(1.0, 2.0),
            "t_2cm_ms": cpp.arrival_time(2.0), "peak_mV": cpp.peak_V,
            "max_abs_dV_cpp_vs_numpy": dV,
        },
        "ratios": {"cpp_vs_numpy_time_to_solution": t_np / t_cpp, "cpp_vs_numpy_cpu_time": cpu_np / cpu_cpp},
        "notes": "time to solution of the HH-1 converged case (SPEC.md §1.2: c = 0.2104 +- 0.001 cm/ms); "
                 "both codes measured once in the same run (full mode)",
    }


BENCHMARKS = {
    "hh_cable_node_steps": node_steps,
    "hh_converged_time_to_solution": converged_time_to_solution,
}
