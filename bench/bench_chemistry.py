"""Calcium kinetics + activation (SPEC.md §3.2) for many nodes: C++ vs NumPy.

Both sides run the same algorithm: forward Euler with chi at t_n, the pulse
train carried by two decaying accumulators per node (A, B; chi = (A - B)/(tau1 -
tau2)), flushed to zero below 1e-280, pulses added as they arrive, and per-node
window statistics (mean/min/max [Ca], mean/min/max alpha) accumulated every step.
NumPy: preallocated arrays, in-place ufuncs, one thread. C++: blocks of 256
nodes kept in L1 over all steps, one thread (the ratio) and the OpenMP default.
Full size: 10^6 nodes x 10^3 steps (dt = 0.01 s, 10 s), 3 arrival times per node.
"""
from __future__ import annotations

import time

import numpy as np

from myoscale import chemistry
from myoscale import _core

from ._common import best_time

FLUSH = 1e-280


def _arrivals(n_nodes: int, per_node: int, t_end: float, seed: int = 0) -> chemistry.ArrivalLists:
    rng = np.random.default_rng(seed)
    times = np.sort(rng.uniform(0.0, t_end, (n_nodes, per_node)), axis=1).ravel()
    indptr = np.arange(0, n_nodes * per_node + 1, per_node, dtype=np.int64)
    return chemistry.ArrivalLists(indptr, times)


def numpy_calcium(p: chemistry.CalciumParameters, al: chemistry.ArrivalLists, dt: float, n_steps: int):
    """Reference: the C++ forward-Euler kernel's algorithm in vectorized NumPy (stats over all t_n)."""
    n = al.n_nodes
    node = np.repeat(np.arange(n), np.diff(al.indptr))
    # A pulse at t_i enters the accumulators at the end of the step with t_n < t_i <= t_{n+1}.
    k = np.maximum(np.ceil(al.times / dt - 1e-12).astype(np.int64), 0)
    for _ in range(2):  # the same float comparison as the kernel: t_i <= t_{k}
        k = np.where(al.times > k * dt, k + 1, k)
        k = np.where((k > 0) & (al.times <= (k - 1) * dt), k - 1, k)
    order = np.argsort(k, kind="stable")
    k, node_e, t_e = k[order], node[order], al.times[order]
    w1 = np.exp(-(k * dt - t_e) / p.tau1)
    w2 = np.exp(-(k * dt - t_e) / p.tau2)
    ptr = np.searchsorted(k, np.arange(n_steps + 2))
    c = 1.0 / (p.tau1 - p.tau2)
    d1, d2 = np.exp(-dt / p.tau1), np.exp(-dt / p.tau2)
    mu2 = p.mu * p.mu
    x = np.full(n, p.ca0)
    A = np.zeros(n)
    B = np.zeros(n)
    s0 = slice(ptr[0], ptr[1])
    np.add.at(A, node_e[s0], w1[s0])
    np.add.at(B, node_e[s0], w2[s0])
    t1, t2, t3 = np.empty(n), np.empty(n), np.empty(n)
    mask = np.empty(n, dtype=bool)
    s_ca, s_al = np.zeros(n), np.zeros(n)
    mn_ca, mx_ca = np.full(n, np.inf), np.full(n, -np.inf)
    mn_al, mx_al = np.full(n, np.inf), np.full(n, -np.inf)

    def observe():
        np.add(s_ca, x, out=s_ca)
        np.minimum(mn_ca, x, out=mn_ca)
        np.maximum(mx_ca, x, out=mx_ca)
        np.multiply(x, x, out=t1)
        np.add(t1, mu2, out=t2)
        np.divide(t1, t2, out=t1)
        np.add(s_al, t1, out=s_al)
        np.minimum(mn_al, t1, out=mn_al)
        np.maximum(mx_al, t1, out=mx_al)

    observe()
    for step in range(n_steps):
        np.subtract(A, B, out=t1)
        np.multiply(t1, c * p.r0, out=t1)  # R0 chi
        np.multiply(x, -1.0 / p.ca_star, out=t2)
        np.add(t2, 1.0, out=t2)
        np.multiply(t1, t2, out=t1)  # release
        np.add(x, p.km, out=t3)
        np.divide(x, t3, out=t3)
        np.multiply(t3, p.vm, out=t3)  # uptake
        np.subtract(t1, t3, out=t1)
        np.multiply(t1, dt, out=t1)
        np.add(x, t1, out=x)
        for acc, d in ((A, d1), (B, d2)):
            np.multiply(acc, d, out=acc)
            np.less(acc, FLUSH, out=mask)
            np.putmask(acc, mask, 0.0)
        s = slice(ptr[step + 1], ptr[step + 2])
        if s.stop > s.start:
            np.add.at(A, node_e[s], w1[s])
            np.add.at(B, node_e[s], w2[s])
        observe()
    m = n_steps + 1
    return s_ca / m, mn_ca, mx_ca, s_al / m, mn_al, mx_al


def _timed(fn, repeat):
    """Best (wall, CPU-of-this-thread) time: both one-thread runs are on this thread,
    so the CPU-time ratio is robust to other processes sharing the machine."""
    best_wall, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.thread_time()
        fn()
        best_wall = min(best_wall, time.perf_counter() - w0)
        best_cpu = min(best_cpu, time.thread_time() - c0)
    return best_wall, best_cpu


def _cpp(p, al, dt, n_steps, threads):
    opts = _core.CalciumRunOptions(t_start=0.0, dt=dt, n_steps=n_steps, scheme="forward_euler", has_window=True,
                                   window_lo=0.0, window_hi=n_steps * dt, threads=threads)
    return _core.integrate_calcium(params=p, indptr=al.indptr, times=al.times, ca0=None, options=opts)


def calcium_many_nodes(quick: bool) -> dict:
    n_nodes = 10_000 if quick else 1_000_000
    n_steps = 1000
    dt = 0.01
    per_node = 3
    p = chemistry.calcium_parameters("rat")
    al = _arrivals(n_nodes, per_node, n_steps * dt)
    repeat = 3 if quick else 1

    r1 = {}
    t_cpp1, cpu_cpp1 = _timed(lambda: r1.setdefault("r", _cpp(p, al, dt, n_steps, 1)), repeat)
    t_cppN = best_time(lambda: _cpp(p, al, dt, n_steps, 0), repeat)
    ref = {}
    t_np, cpu_np = _timed(lambda: ref.setdefault("r", numpy_calcium(p, al, dt, n_steps)), 1)

    st = r1["r"]["stats"]
    names = ("mean_ca", "min_ca", "max_ca", "mean_alpha", "min_alpha", "max_alpha")
    max_diff = max(float(np.max(np.abs(st[k] - v))) for k, v in zip(names, ref["r"]))
    node_steps = n_nodes * n_steps
    # Working state per node: x, A, B and 6 statistics accumulators (72 B); the
    # kernel holds it in L1-resident blocks of 256 nodes, NumPy in 12 full-length
    # float arrays (+ a bool mask). Main memory per node on the C++ side: the
    # arrival lists (8 B/time + 8 B indptr) and the 7 output arrays (56 B).
    state_bytes = 9 * 8
    return {
        "figures": {
            "n_nodes": n_nodes,
            "n_steps": n_steps,
            "arrivals_per_node": per_node,
            "cpp_1thread_s": t_cpp1,
            "cpp_threads_s": t_cppN,
            "numpy_1thread_s": t_np,
            "cpp_1thread_cpu_s": cpu_cpp1,
            "numpy_1thread_cpu_s": cpu_np,
            "cpp_cpu_ns_per_node_step": 1e9 * cpu_cpp1 / node_steps,
            "numpy_cpu_ns_per_node_step": 1e9 * cpu_np / node_steps,
            "max_abs_diff_cpp_vs_numpy": max_diff,
            "state_bytes_per_node": state_bytes,
            "output_bytes_per_node": 7 * 8,
            "arrival_bytes_per_node": 8 * per_node + 8,
            "numpy_working_bytes_per_node": 12 * 8 + 1,
            "has_openmp": bool(_core.has_openmp),
        },
        "ratios": {"cpp_vs_numpy_1thread_cpu": cpu_np / cpu_cpp1, "cpp_vs_numpy_1thread_wall": t_np / t_cpp1,
                   "cpp_threads_vs_numpy_wall": t_np / t_cppN},
        "notes": "forward Euler (SPEC.md §3.2) + activation statistics every step, same algorithm both sides; "
                 "ratio from CPU time of this thread (robust on a shared machine), wall ratios alongside; "
                 "state 72 B/node (x, A, B + 6 accumulators) kept in L1 blocks by C++; C++ main memory per node: "
                 "arrivals 8 B/time + 8 B, outputs 56 B; the C++ block kernel has an AVX2 clone chosen at load time",
    }


BENCHMARKS = {"chemistry_calcium": calcium_many_nodes}
