"""FitzHugh-Nagumo FTCS on a long cable (SPEC.md §1.3 (a), eq 4.36): C++ fused
single pass vs a careful NumPy implementation of the same algorithm, against
the machine's memory-bandwidth bound (STREAM triad, same run).

Variant measured: **W active** (V by FTCS, W by forward Euler), set S1,
dx = 0.1, dt = 0.004 (< 2/403), Neumann ghost ends, the §1.3 front as initial
state, and a per-step non-finite check in both codes.

Bytes per node-update (STREAM convention, no write-allocate traffic): read V
and W, write V' and W' = 32 B. The bound is triad_GBps * 1e9 / 32 node-updates/s.
"""
from __future__ import annotations

import time

import numpy as np

from myoscale import _core
from myoscale.excitation import fitzhugh_nagumo as fhn

from ._common import best_time, last_level_cache_bytes, stream_bandwidth

BYTES_PER_NODE_UPDATE = 32  # V, W read + V', W' written, 8 B each
DX, DT = 0.1, 0.004


def _initial_state(n: int):
    vr, wr = fhn.rest_state("S1")
    v = np.full(n, 1.2)
    v[: max(2, n // 5)] = -2.0  # a front at 20 % of the cable
    return v, np.full(n, wr)


class NumpyFtcs:
    """FTCS with forward-Euler W, one ufunc pass per operation, all arrays preallocated.

    V' = V (1 + dt (c2 - 2r)) + dt r (V_{m-1} + V_{m+1}) - dt c3/3 V^3 + dt c4 W
    W' = W (1 - dt b/c5) - (dt/c5) V + dt a/c5,   r = c1/dx^2, Neumann ghosts at the ends.
    """

    def __init__(self, v, w, params=fhn.parameter_set("S1"), dt=DT, dx=DX):
        self.v, self.w = v, w
        self.vn, self.wn, self.tmp = np.empty_like(v), np.empty_like(v), np.empty_like(v)
        p, r = params, params.c1 / dx ** 2
        self.k_self = 1.0 + dt * (p.c2 - 2.0 * r)
        self.k_nb = dt * r
        self.k_cub = -dt * p.c3 / 3.0
        self.k_w = dt * p.c4
        self.kw_self = 1.0 - dt * p.b / p.c5
        self.kw_v = -dt / p.c5
        self.kw_0 = dt * p.a / p.c5

    def step(self, n_steps: int) -> None:
        for _ in range(n_steps):
            v, w, vn, wn, tmp = self.v, self.w, self.vn, self.wn, self.tmp
            np.add(v[:-2], v[2:], out=vn[1:-1])  # neighbour sum, Neumann ghosts at the ends
            vn[0] = 2.0 * v[1]
            vn[-1] = 2.0 * v[-2]
            np.multiply(vn, self.k_nb, out=vn)
            np.multiply(v, self.k_self, out=tmp)
            np.add(vn, tmp, out=vn)
            np.multiply(v, v, out=tmp)  # V*V*V, not V**3
            np.multiply(tmp, v, out=tmp)
            np.multiply(tmp, self.k_cub, out=tmp)
            np.add(vn, tmp, out=vn)
            np.multiply(w, self.k_w, out=tmp)
            np.add(vn, tmp, out=vn)
            np.multiply(w, self.kw_self, out=wn)
            np.multiply(v, self.kw_v, out=tmp)
            np.add(wn, tmp, out=wn)
            np.add(wn, self.kw_0, out=wn)
            if not np.isfinite(vn.sum()):  # one read pass, like the C++ fused check
                raise FloatingPointError("non-finite state")
            self.v, self.vn = vn, v
            self.w, self.wn = wn, w


def _check_same_algorithm() -> float:
    """Max |C++ - NumPy| after 50 steps on 2,000 nodes (must be round-off)."""
    p = fhn.parameter_set("S1")
    v, w = _initial_state(2000)
    ref = NumpyFtcs(v.copy(), w.copy())
    ref.step(50)
    _core.fhn_ftcs_advance(p, DT, DX, v, w, 50)
    return float(max(np.abs(v - ref.v).max(), np.abs(w - ref.w).max()))


def ftcs(quick: bool) -> dict:
    n = 100_000 if quick else 10_000_000
    steps_cpp = 20 if quick else 30
    steps_np = 5 if quick else 4
    repeat = 3
    p = fhn.parameter_set("S1")
    max_diff = _check_same_algorithm()
    # STREAM before and after the stencil timings, best of both (the machine may be shared).
    bw_before = stream_bandwidth(quick)

    # C++ and NumPy timings are interleaved (best of `repeat` each) so that load
    # from other processes on a shared machine hits both alike.
    v, w = _initial_state(n)
    sv, sw = np.empty_like(v), np.empty_like(v)
    ref = NumpyFtcs(*_initial_state(n))
    _core.fhn_ftcs_advance(p, DT, DX, v, w, 2, None, sv, sw)  # warm-up: touch the pages
    ref.step(1)
    t_cpp = t_frozen = t_np = float("inf")
    for _ in range(repeat):
        t_cpp = min(t_cpp, best_time(lambda: _core.fhn_ftcs_advance(p, DT, DX, v, w, steps_cpp, None, sv, sw), 1))
        t_np = min(t_np, best_time(lambda: ref.step(steps_np), 1))
        # Frozen W (the travelling-front case): V only, 16 B per node-update; reported, not the headline.
        t_frozen = min(t_frozen, best_time(
            lambda: _core.fhn_ftcs_advance(p, DT, DX, v, None, steps_cpp, -0.62426, sv, None), 1))
    del sv, sw, ref
    cpp_rate = n * steps_cpp / t_cpp
    cpp_frozen_rate = n * steps_cpp / t_frozen
    np_rate = n * steps_np / t_np

    bw_after = stream_bandwidth(quick)
    bw = max(bw_before, bw_after, key=lambda b: b["triad_gbs"])
    bound = bw["triad_gbs"] * 1e9 / BYTES_PER_NODE_UPDATE
    footprint = 4 * 8 * n  # V, W and their next-step buffers
    return {
        "figures": {
            "nodes": n,
            "cpp_node_updates_per_s": cpp_rate,
            "numpy_node_updates_per_s": np_rate,
            "cpp_GBps_effective": cpp_rate * BYTES_PER_NODE_UPDATE / 1e9,
            "stream_triad_GBps": bw["triad_gbs"],
            "stream_copy_GBps": bw["copy_gbs"],
            "bandwidth_bound_node_updates_per_s": bound,
            "cpp_fraction_of_bound": cpp_rate / bound,
            "cpp_frozen_w_node_updates_per_s": cpp_frozen_rate,
            "cpp_frozen_w_fraction_of_bound_16B": cpp_frozen_rate * 16 / (bw["triad_gbs"] * 1e9),
            "numpy_fraction_of_bound": np_rate / bound,
            "bytes_per_node_update": BYTES_PER_NODE_UPDATE,
            "footprint_bytes": footprint,
            "llc_bytes": last_level_cache_bytes(),
            "steps_cpp": steps_cpp,
            "steps_numpy": steps_np,
            "max_abs_diff_cpp_vs_numpy": max_diff,
        },
        "ratios": {"cpp_over_numpy": cpp_rate / np_rate, "cpp_over_bandwidth_bound": cpp_rate / bound},
        "notes": ("FHN FTCS, W active (forward Euler), S1, dx=0.1, dt=0.004, single thread both; C++ fused single "
                  "pass (fhn_ftcs_step, AVX2/FMA clone picked at load time where the CPU has it) vs NumPy with "
                  "preallocated arrays, out= ufuncs, V*V*V (15 ufunc passes + 1 check pass per step); "
                  f"{BYTES_PER_NODE_UPDATE} B/node-update (read V,W; write V',W'; no write-allocate counted, as "
                  "STREAM); bound = triad bandwidth / 32 B. Frozen-W C++ rate reported separately (16 B/node-update)"),
    }


BENCHMARKS = {"fhn_ftcs": ftcs}


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    t0 = time.perf_counter()
    print(json.dumps(ftcs("--quick" in sys.argv)), time.perf_counter() - t0)
