"""3D anisotropic FitzHugh-Nagumo, RK Galerkin (SPEC.md §1.5): node-steps per second of the
lumped forward-Euler step, C++ vs a SciPy sparse implementation of the same step (same run),
against the memory-bandwidth bound (STREAM triad, same run), and the IMEX option's time to
the same arrival times.

Step (per node-step, what both codes do): V^h at the 27 Gauss points of every cell (Ψ_q d),
f(V^h, W) and forward-Euler W there, F = Ψ_q^T (w f), d' = d + dt (F - c1 K d) / M_L.
C++ keeps Ψ_q as blocks shared by the cells whose blocks agree (27 on a box grid; only the
nonzero entries, 512 per cell), works through the cells of a block 16 at a time (AVX2 when the CPU
has it: V = B d_loc by rows, the FHN update at the points and G = B^T r by columns, all SIMD over
the 16 cells), adds each cell's results into F in place and fuses K d and the update in one pass
over the nodes; SciPy holds Ψ_q and Ψ_q^T as CSR matrices (int32 indices) and K (the same CSR, 125
entries per row) and does the elementwise parts with NumPy.

The lumped step runs in tiles of 1024 consecutive cells: a tile's reaction pass, then the
update of the nodes whose last cell is in it (F and d are still in cache); K's rows read their
columns as I + the offsets of a shared row pattern (one per class of distance to the boundary on
a grid); rows with a shared pattern whose values agree with the pattern's first row within 1e-12
relative (every interior row with uniform fibres) read that row's values, in cache, and four
consecutive such nodes are updated together (SIMD over the nodes, each lane one row's sum in
sum4's order). Neighbouring cells of a grid row whose node lists are shifted by one read d and add into
F through contiguous runs. F's sums run in a fixed order (tile, cell group, local node, cell) that
does not depend on the threads (a node shared by two threads' ranges takes the later thread's
terms from side entries, added after the region in that order): 1 and 2 threads bit-identical.
Against main 4171ea8 (per-cell results written node-major, then summed per node with four
partial sums) only F's summation order and the shared K rows' values (1e-15 relative) changed:
arrivals move by round-off (max 2.2e-16 ms on lumped 1/2 threads, oblique, voxel-mask, ball +
event cases); IMEX and consistent bit-identical.
Round 7 (profiled with perf record on 1,500 steps of the 3D-1 kernel, 1 thread): the d gathers and
F's scattered adds were 30 % of the reaction pass (a vector add into F read the lanes the previous
local node had just stored, shifted by one node: store-forwarding stalls) and the four-node K update
ran in a baseline (SSE2) copy with its sums spilled to the stack. Now a group of the lumped step is,
where a grid row gives one, a run of 8-16 consecutive cells whose node lists are shifted by one: it
reads d in place (lane j of local node a: d[n0[a] + j]), and per line of consecutive nodes of the
list sums the line's results in registers (two chains per lane) and adds them into F with one vector
per 4 nodes; lumped_node4 is inlined into the AVX2 clone and written with explicit 4-double vectors.
Other groups (irregular node sets, the boundary cells of a grid, rows shorter than 8 cells) keep the
gather path. F's sums per node run in another order on run groups (round-off: arrivals within 1.1e-16
ms of main 0f582a5, states within 9e-16, over the lumped 1 / 2 threads (15 x 17 x 15), oblique,
column, voxel-mask, ball + event cases; 3.3e-16 after 50 steps at 3D-1); 1 and 2 threads
bit-identical; IMEX and consistent bit-identical (their path is unchanged). Kernel alone, this branch against main 0f582a5 back to
back, alternating processes, CPU time, 1 thread, best of 3 per process (2026-12-18 05:00-05:45 UTC):
3D-1 at load 2: 211-236 ns per node-step against 259-300 (pairwise 1.17-1.31x; best against best
1.23x); at load 6-10: 229-237 against 293-317 (1.24-1.28x). 47^3 at load 2-8: 249-266 ns against
291-310 (best against best 1.17x; one run of each was disturbed, 386 and 317). Short of the 1.25x
aimed at, at 10^5 clearly. What is left (perf, 3D-1): the run path's V = B d and G = B^T r are load
bound (per entry two index loads, the broadcast and four or five unaligned 32-byte vector loads,
3/8 of them split across cache lines), W's transposes into the lanes and back ~15 % of the
reaction pass, the boundary cells (27 % of the cells at 3D-1) keep the gather path. step_bytes()
still counts the d gathers and per-slot F adds that run groups no longer make (L1/L2 accesses):
the bound below is the old count. ``python -m bench monodomain`` on this branch (05:46 UTC, load
1.3-1.9, STREAM triad 15.6 GB/s, CPU time, best of 3): 3D-1 4.88e6 node-steps/s against SciPy 0.455e6
(10.7x; SciPy's figure was 0.73-0.96e6 in the lead's runs: compare 4.88e6 with their 3.5-4.2e6), 0.86
of the bound; 10^5 3.59e6 against 0.560e6 (6.4x), 0.72 of the bound; 2 threads (wall) 6.0e6 and 5.4e6;
C++ vs SciPy after 10 steps 2.4e-15 apart; IMEX 0.43x of forward Euler (0.82 % arrival error). The
SciPy reference is the same step (Ψ_q d, the FHN update at
the points, Ψ_q^T r, K d, the lumped update); besides it sums d once per step for a finiteness check
(O(N), under 1 % of its step), which the C++ kernel does not (run_monodomain checks V^h per step).
Sum factorization does not apply: the linear-basis RK block of an interior cell is not a tensor
product (best Kronecker approximation 5e-4 relative; the exact block is a sum of four Kronecker
terms, more FLOPs than the 512 sparse entries).

Bytes per node-step (the bound's count, ``MonodomainSystem.step_bytes() / N``, every access the
step makes, cache-resident ones included): per cell its node list (4 B x 64, gathering d: 8 B x
64), block index and position, W read and written (16 B x 27), its results added into F (read +
write, 16 B x 64); per node F read and reset, K's values (8 B x 125; the column indices come from
the shared row patterns, 4 B per row) and row pointer, d, M_L, d' (and d' copied back), its entry
in the tile's node list; the shared blocks once (they stay in cache). The d gathers and F adds
(24 B of the 28 B per cell node) hit L1/L2: the DRAM traffic is well below this count (K's values
and W are most of it).

Measured (2026-12-18 02:20 UTC, load 9-16 on the 2 cores, CPU time, 1 thread, the kernel alone,
this branch against main 4171ea8 back to back, best of 5 / 3): 3D-1 3.64e6 node-steps/s against
1.90e6 (1.92x); 47^3 3.18e6 against 1.61e6 (1.97x). ``python -m bench monodomain`` in that load
(SciPy in the same run): 3D-1 4.0x SciPy (2.99e6 vs 0.74e6, load 18) and 3.1x (2.12e6 vs 0.69e6,
load 16, beside a test run: the 0.1 s timings at 3D-1 are noisy), 47^3 5.2x and 6.4x; the STREAM
figure (6.6 and 1.9 GB/s under that load) makes the bound ratios meaningless there; the idle run
is the lead's. IMEX: 0.45-0.55x of forward Euler (dt 0.004, 0.82 % arrival error). Sizes:
--quick a 13 x 17 x 11 grid; full the 3D-1 box (21 x 29 x 17 = 10,353 nodes) and a 47^3 =
103,823-node box (memory in ``memory_bytes``).

Idle re-run by the lead after the merge (2026-12-18 ~02:50 UTC, main 2245eae, load 1.0, two runs
back to back, CPU time, best of 3; STREAM triad 16.7 / 17.0 GB/s, below the 21.1 GB/s of the same
machine an hour earlier): 3D-1 3.83e6 / 3.53e6 node-steps/s per core against SciPy 0.81e6 / 0.73e6
= 4.70x / 4.86x, 2,762 B per node-step, 0.63 / 0.57 of the bandwidth bound; 10^5 2.92e6 / 2.72e6
against 0.60e6 / 0.62e6 = 4.84x / 4.42x, 3,119 B, 0.54 / 0.50 of the bound; 2 threads (wall)
2.94e6 / 5.41e6 at 3D-1 (the 0.1 s timing is noisy) and 3.64e6 / 3.67e6 at 10^5; IMEX 0.49x /
0.50x of forward Euler. Before this round (main 4171ea8, same machine idle, 01:16 UTC, STREAM
21.1 GB/s): 2.62e6 (2.86x SciPy, 0.37 of the bound) and 2.00e6 (3.09x, 0.32). The bound goal
(within 2x, >= 0.5) holds at 1 thread at both sizes; the 5x-SciPy goal per core is not met
(4.4-4.9x).

Idle re-run by the lead after round 7's merge (2026-12-18 05:51-05:55 UTC, main 9593fa3, load
0.7-1.9, two runs back to back; STREAM triad 18.9 / 14.9 GB/s): 3D-1 4.85e6 / 4.45e6 node-steps/s
per core against SciPy 0.86e6 / 0.74e6 = 5.61x / 6.06x, 0.71 / 0.82 of the bound; 10^5 4.16e6 /
3.35e6 against 0.66e6 / 0.61e6 = 6.28x / 5.54x, 0.69 / 0.70 of the bound (step_bytes still counts
the gathers the run groups no longer make); 2 threads (wall) 7.9x / 8.5x SciPy at 3D-1 and 6.2x / 9.6x at 10^5; IMEX 0.46x / 0.51x
of forward Euler (0.82 % arrival error at dt 0.004). The same machine at 04:30 UTC with main
0f582a5: 4.21e6 vs 0.96e6 (4.39x) and 3.47e6 vs 0.69e6 (5.05x). Both goals (>= 5x SciPy per core,
within 2x of the bandwidth bound) hold at both sizes in both runs.
"""
from __future__ import annotations

import os
import time

import numpy as np
import scipy.sparse as sp

from myoscale import _core
from myoscale.excitation import fitzhugh_nagumo as fhn
from myoscale.excitation import monodomain as mono
from myoscale.meshfree import RKApproximation

from ._common import best_time, stream_bandwidth


def best_cpu_time(fn, repeat: int = 3) -> float:
    """Best CPU time: both codes run on one thread, so CPU time is core time."""
    return best_time(fn, repeat, clock=time.process_time)


SPACING = (0.3, 0.5, 0.3)
DT = 0.003
IMEX_DTS = (0.004, 0.005, 0.006, 0.008, 0.01, 0.0125, 0.015)  # IMEX steps tried, increasing


class ScipyStep:
    """The same lumped forward-Euler step with scipy.sparse products."""

    def __init__(self, model: mono.Monodomain, params):
        rk = RKApproximation(model.nodeset)
        psi = rk.shape_functions(model.quadrature_points, gradients=False, threads=1).psi.tocsr()
        psi.indices = psi.indices.astype(np.int32)
        psi.indptr = psi.indptr.astype(np.int32)
        self.psi, self.psiT = psi, psi.T.tocsr()
        self.K = model.stiffness()
        self.wq = model._sys.quadrature_weights
        self.ml = model.lumped_mass
        self.p = params

    def step(self, d, w, n):
        p, dt = self.p, DT
        for _ in range(n):
            vq = self.psi @ d
            r = self.wq * (p.c2 * vq - p.c3 / 3.0 * vq * vq * vq + p.c4 * w)
            w += dt * (-(vq - p.a + p.b * w) / p.c5)
            d = d + dt * (self.psiT @ r - p.c1 * (self.K @ d)) / self.ml
            if not np.isfinite(d.sum()):
                raise FloatingPointError("non-finite state")
        return d, w


def _model(shape):
    return mono.Monodomain.box(shape, SPACING, fibres=(0.0, 1.0, 0.0), threads=1)


def _state(m, params):
    vr, wr = fhn.rest_state(params)
    d = np.full(m.n_nodes, vr)
    d[m.nodes[:, 1] > m.nodes[:, 1].max() - 1.0] = -2.0  # an excited slab: the front moves
    return d, np.full(m.n_quadrature, wr)


def _rates(shape, steps_cpp, steps_np, with_numpy=True):
    params = fhn.parameter_set("S3")
    t0, c0 = time.perf_counter(), time.process_time()
    m = _model(shape)
    t_build, c_build = time.perf_counter() - t0, time.process_time() - c0
    d, w = _state(m, params)
    K = m.stiffness()
    out = {"nodes": m.n_nodes, "assembly_s": t_build, "assembly_cpu_s": c_build, "memory_bytes": m.memory_bytes,
           "memory_bytes_per_node": m.memory_bytes / m.n_nodes, "psi_blocks": int(m._sys.n_blocks),
           "stiffness_entries_per_row": K.nnz / m.n_nodes,
           "bytes_per_node_step": m._sys.step_bytes() / m.n_nodes}
    t_cpp = best_cpu_time(lambda: _core.monodomain_euler_steps(m._sys, params, DT, steps_cpp, d, w, 1))
    out["cpp_node_steps_per_s"] = m.n_nodes * steps_cpp / t_cpp
    # both cores (wall time: the threads' CPU times add up); meaningful only on an idle machine
    t_par = best_time(lambda: _core.monodomain_euler_steps(m._sys, params, DT, steps_cpp, d, w, 2))
    out["cpp_2_threads_node_steps_per_s_wall"] = m.n_nodes * steps_cpp / t_par
    if with_numpy:
        ref = ScipyStep(m, params)
        # same algorithm: 10 steps, max difference (round-off)
        dc, wc = _core.monodomain_euler_steps(m._sys, params, DT, 10, d, w, 1)
        dn, wn = ref.step(d.copy(), w.copy(), 10)
        out["max_abs_diff_cpp_vs_scipy"] = float(max(np.abs(dc - dn).max(), np.abs(wc - wn).max()))
        t_np = best_cpu_time(lambda: ref.step(d.copy(), w.copy(), steps_np))
        out["scipy_node_steps_per_s"] = m.n_nodes * steps_np / t_np
        t_np_wall = best_time(lambda: ref.step(d.copy(), w.copy(), steps_np))
        out["scipy_node_steps_per_s_wall"] = m.n_nodes * steps_np / t_np_wall
        out["scipy_index_dtypes"] = sorted({str(a.dtype) for M in (ref.psi, ref.psiT, ref.K)
                                            for a in (M.indices, M.indptr)})
    return m, out


def monodomain(quick: bool) -> dict:
    bw = stream_bandwidth(quick)
    figures = {}
    ratios = {}
    sizes = [("quick", (13, 17, 11), 20, 5)] if quick else [("3d1", (21, 29, 17), 30, 5),
                                                            ("1e5", (47, 47, 47), 5, 1)]
    model = None
    for label, shape, sc, sn in sizes:
        m, f = _rates(shape, sc, sn)
        model = model or m
        bound = bw["triad_gbs"] * 1e9 / f["bytes_per_node_step"]
        f["bandwidth_bound_node_steps_per_s"] = bound
        figures[label] = f
        ratios[f"{label}_cpp_over_scipy"] = f["cpp_node_steps_per_s"] / f["scipy_node_steps_per_s"]
        ratios[f"{label}_cpp_over_bandwidth_bound"] = f["cpp_node_steps_per_s"] / bound
        # both cores for C++ (wall), one thread for SciPy (its sparse products are serial; wall)
        ratios[f"{label}_cpp_2_threads_over_scipy_wall"] = (f["cpp_2_threads_node_steps_per_s_wall"] /
                                                           f["scipy_node_steps_per_s_wall"])
        ratios[f"{label}_cpp_2_threads_over_bandwidth_bound"] = f["cpp_2_threads_node_steps_per_s_wall"] / bound
        del m
    # IMEX vs forward Euler: time to the same arrival times on a column along the fibres. IMEX is
    # stable up to 2/max|f'| (0.067 ms with S3), but its arrival times drift from forward Euler's
    # as dt grows: it runs at the largest of IMEX_DTS whose arrivals stay within 1 % (a search
    # over the candidates, not timed); forward Euler at its own step (min(0.003, 0.9 dt_c)).
    col = mono.Monodomain.box((3, 29, 3) if quick else (7, 29, 7), SPACING,
                              origin=(2.7 if quick else 2.1, 0.0, 2.1 if quick else 1.5), fibres=(0.0, 1.0, 0.0),
                              threads=1)
    zone = mono.slab(1, 11.5, 12.5)
    t0 = time.process_time()
    r_fe = col.run("S3", t_end=3.0, zones=zone)
    t_fe = time.process_time() - t0
    ok = np.isfinite(r_fe.arrival) & (col.nodes[:, 1] <= 10.0)

    def arrival_error(r):
        return float(np.max(np.abs(r.arrival[ok] - r_fe.arrival[ok]) / r_fe.arrival[ok]))

    search = {}
    dt_imex = DT  # forward Euler's step if even the first candidate is off by more than 1 %
    for dt in IMEX_DTS:
        search[f"{dt:g}"] = err = arrival_error(col.run("S3", t_end=3.0, zones=zone, scheme="imex", dt=dt))
        if err <= 0.01:
            dt_imex = dt
        else:
            break
    t0 = time.process_time()
    r_im = col.run("S3", t_end=3.0, zones=zone, scheme="imex", dt=dt_imex)
    t_im = time.process_time() - t0
    figures["imex"] = {"nodes": col.n_nodes, "euler_s": t_fe, "imex_s": t_im, "imex_dt": dt_imex, "euler_dt": r_fe.dt,
                       "imex_dt_bound": r_im.stability.dt_bound, "max_rel_arrival_error": arrival_error(r_im),
                       "max_rel_arrival_error_by_dt": search,
                       "cg_iterations_per_step": r_im.cg_iterations / max(1, r_im.steps_done)}
    ratios["imex_speedup_over_euler"] = t_fe / t_im
    figures["stream_triad_GBps"] = bw["triad_gbs"]
    figures["load_average_1min_at_end"] = os.getloadavg()[0]
    figures["threads"] = {"cpp": 1, "cpp_2_threads": 2, "scipy": 1}
    return {
        "figures": figures,
        "ratios": ratios,
        "notes": ("RK-Galerkin FHN, S3, fibres e_y, D_loc = diag(1, 0.1, 0.1), spacing (0.3, 0.5, 0.3) cm, "
                  "lumped forward Euler dt = 0.003 ms, single thread both, CPU time (best of 3); C++ shared sparse Psi "
                  "blocks (16 cells at a time, AVX2 clone) + F added in place, fused K/update vs scipy.sparse CSR products (Psi_q, Psi_q^T, "
                  "K); bound = STREAM triad / bytes per node-step (step_bytes). IMEX at the largest step of IMEX_DTS within 1 % of forward Euler's arrivals (CG, Jacobi, extrapolated warm start) vs forward Euler at 0.003 on a column, CPU time. cpp_2_threads: wall time on both cores."),
    }


BENCHMARKS = {"monodomain": monodomain}


if __name__ == "__main__":  # pragma: no cover
    import json
    import sys

    print(json.dumps(monodomain("--quick" in sys.argv), indent=1))
