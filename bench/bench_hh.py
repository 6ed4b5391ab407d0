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
* ``hh_time_to_accuracy``: time to reach 0.2 % of the converged conduction speed
  (SPEC.md §1.2 cable, speed between 1 and 2 cm) for myoscale's backward Euler
  and Crank-Nicolson and NEURON's backward Euler and Crank-Nicolson
  (``secondorder = 2``), all in the same run. NEURON (``pip install neuron``, the
  ``bench`` extra) is optional: without it the benchmark says it skipped NEURON.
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
    t_cn = best_time(lambda: solve_cable(**args, params=p, scheme="crank_nicolson"), repeat=3)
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
            "cpp_crank_nicolson_s": t_cn, "cpp_crank_nicolson_node_steps_per_s": ns / t_cn,
            "state_bytes_per_node": STATE_BYTES_PER_NODE, "workspace_bytes_per_node": WORK_BYTES_PER_NODE,
            "max_abs_dV_cpp_vs_numpy": dV,
        },
        "ratios": {"cpp_vs_numpy_node_steps": t_np / t_cpp, "cpp_vs_numpy_cpu_time": cpu_np / cpu_cpp,
                   "crank_nicolson_vs_backward_euler_node_steps": t_cpp / t_cn},
        "notes": "backward Euler + Mascagni fixed point (tol 1e-8 mV), dx = dt = 0.01, from rest with the "
                 "HH-1 stimulus; every fixed-point iteration is one Thomas solve plus one rate/gate pass over "
                 "all nodes. NumPy/SciPy: solve_banded + ufuncs, one exp per iteration. Single thread. "
                 "Crank-Nicolson (Hines): one Thomas solve and one rate/gate pass (3 more exponentials) per step.",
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


# --- time to a given accuracy, against NEURON -----------------------------------------------

ACCURACY = 2e-3  # 0.2 % of the converged speed (issue #14)
SPEED_X = (1.0, 2.0)  # cm: c = 1 cm/(t(2) - t(1)) (SPEC.md §1.2)
# Every dx divides 1 cm (nodes on 1 and 2 cm) and 3 cm; every dt divides Ts = 0.2 ms and 12 ms.
DX_FULL = (0.02, 0.0125, 0.01, 0.008, 0.00625, 0.005)
DT_FULL = (0.05, 0.04, 0.025, 0.02, 0.0125, 0.01, 0.008, 0.005, 0.004, 0.0025, 0.002, 0.001, 0.0005)
DX_QUICK = (0.02, 0.01)
DT_QUICK = (0.04, 0.02, 0.01, 0.005)
NEURON_REST_MV = -65.0  # NEURON's hh.mod rates are SPEC.md §1.2's at V = v - (-65): rest 0 <-> -65 mV


def _cpu(fn):
    """(result, CPU seconds, wall seconds): the CPU time is the figure on a shared machine."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.process_time() - c0, time.perf_counter() - w0


def _arrival(t0: float, dt: float, V: np.ndarray, level: float = 50.0) -> float:
    """First V >= level, linearly interpolated between time levels (SPEC.md §1.2); NaN if never."""
    k = np.flatnonzero(V >= level)
    if k.size == 0 or k[0] == 0:
        return float("nan")
    k = int(k[0])
    return t0 + (k - 1 + (level - V[k - 1]) / (V[k] - V[k - 1])) * dt


class NeuronCable:
    """The SPEC.md §1.2 cable in NEURON (one section, ``nseg = length/dx``).

    Units: NEURON takes um, ms, mV, S/cm^2, uF/cm^2, Ohm cm, nA. kappa = u a/(2R) mS
    (SPEC.md) equals NEURON's diam/(4 Ra) for diam = 2a and Ra = 1000 R/u Ohm cm;
    g in mS/cm^2 -> S/cm^2 (x 1e-3); Is uA -> nA (x 1e3), an IClamp at x = 0 from
    t = 0 for Ts. The built-in hh mechanism has the classic rates with rest at
    -65 mV: every SPEC potential is shifted by -65 mV (E_Na 115 -> ena 50, E_K -12
    -> ek -77, E_L -> el_hh = E_L - 65, v_init = -65); celsius = 6.3 makes its Q10
    factor 1; usetable_hh = 0 evaluates the rates exactly (not from its 1 mV
    table). NEURON's nodes are the segment centres (i + 1/2) dx plus zero-area end
    nodes, so a V at position x is read at the segment whose centre is x, and the
    arrival at 1 and 2 cm is interpolated linearly in x between the two centres
    that bracket it.
    """

    def __init__(self, h, dx: float, params=None, length: float = 3.0, stimulus_current: float = 10.0,
                 stimulus_duration: float = 0.2, probes=()):
        p = HhParameters() if params is None else params
        self.h, self.dx, self.length = h, dx, length
        self.pc = h.ParallelContext()
        h.celsius = 6.3
        h.usetable_hh = 0
        sec = h.Section(name="hh_cable")
        sec.L = length * 1e4
        sec.diam = 2.0 * p.a * 1e4
        sec.nseg = round(length / dx)
        sec.Ra = 1000.0 * p.R / p.cable_unit_factor
        sec.cm = p.C
        sec.insert("hh")
        for seg in sec:
            seg.hh.gnabar, seg.hh.gkbar, seg.hh.gl = p.g_Na * 1e-3, p.g_K * 1e-3, p.g_L * 1e-3
            seg.hh.el = p.E_L + NEURON_REST_MV
            seg.ena, seg.ek = p.E_Na + NEURON_REST_MV, p.E_K + NEURON_REST_MV
        stim = h.IClamp(sec(0.0))
        stim.delay, stim.dur, stim.amp = 0.0, stimulus_duration, stimulus_current * 1e3
        self.sec, self.stim, self.nseg = sec, stim, sec.nseg
        self._bracket = {}
        for x in SPEED_X:  # the centres (i + 1/2) dx on either side of x
            i0 = int(math.floor(x / dx - 0.5))
            self._bracket[x] = [(i, (i + 0.5) * dx, self._record(i)) for i in (i0, i0 + 1)]
        self.probe_x = []
        self._probes = []
        for x in probes:
            i = int(round(x / dx - 0.5))
            self.probe_x.append((i + 0.5) * dx)
            self._probes.append(self._record(i))

    def _record(self, i: int):
        vec = self.h.Vector()
        vec.record(self.sec((i + 0.5) / self.nseg)._ref_v)
        return vec

    def run(self, dt: float, secondorder: int, t_end: float = 12.0) -> float:
        """Run from rest to t_end; returns the conduction speed between 1 and 2 cm (cm/ms)."""
        h = self.h
        h.dt, h.secondorder = dt, secondorder
        h.finitialize(NEURON_REST_MV)
        self.pc.set_maxstep(10.0)
        self.pc.psolve(t_end)
        self.dt = dt
        return self.speed()

    def arrival_time(self, x: float) -> float:
        (_, x0, v0), (_, x1, v1) = self._bracket[x]
        t0 = _arrival(0.0, self.dt, np.asarray(v0) - NEURON_REST_MV)
        t1 = _arrival(0.0, self.dt, np.asarray(v1) - NEURON_REST_MV)
        return t0 + (x - x0) / (x1 - x0) * (t1 - t0)

    def speed(self) -> float:
        x1, x2 = SPEED_X
        return (x2 - x1) / (self.arrival_time(x2) - self.arrival_time(x1))

    def probe_V(self) -> np.ndarray:
        """(levels, probes): V at the probe centres in SPEC.md's convention (rest = 0)."""
        return np.column_stack([np.asarray(v) for v in self._probes]) - NEURON_REST_MV

    def close(self):
        """Delete the section (NEURON simulates every section that exists)."""
        self._bracket, self._probes, self.stim = {}, [], None
        self.h.delete_section(sec=self.sec)
        self.sec = None


def import_neuron():
    """NEURON's ``h``, or None if NEURON is not installed (its import prints a DISPLAY warning)."""
    try:
        import contextlib
        import io

        with contextlib.redirect_stdout(io.StringIO()):
            from neuron import h
    except ImportError:
        return None
    return h


class _MyoscaleCable:
    """solve_cable at one dx (the same interface as NeuronCable)."""

    def __init__(self, dx: float, scheme: str):
        self.dx, self.scheme = dx, scheme

    def run(self, dt: float) -> float:
        return solve_cable(length=3.0, dx=self.dx, dt=dt, t_end=12.0, arrival_positions=list(SPEED_X),
                           scheme=self.scheme).conduction_speed(*SPEED_X)


def _richardson(coarse: float, fine: float, ratio: float) -> float:
    """Second-order Richardson extrapolation from steps h and h/ratio."""
    return fine + (fine - coarse) / (ratio ** 2 - 1.0)


def _sweep(run, dts, limit_ok, c_star, budget):
    """dt from coarse to fine until |c/c* - 1| <= ACCURACY: ((dt, speed, cpu s) or None, rows [dt, err, cpu]).

    At one dx each scheme's error moves monotonically in dt towards the dx's dt -> 0 limit (see the
    rows), so once both that limit (limit_ok) and the run are within the band every finer dt is too:
    the accuracy is reached and kept, not hit by a lucky cancellation of dx and dt errors. The sweep
    stops early once a run costs more than `budget` CPU seconds (twice the scheme's best so far):
    finer dt cost more still, so they cannot win."""
    rows = []
    if not limit_ok:
        return None, rows
    for dt in dts:
        c, cpu, _ = _cpu(lambda: run(dt))
        err = c / c_star - 1.0
        rows.append([dt, err, cpu])
        if abs(err) <= ACCURACY:
            return (dt, c, cpu), rows
        if cpu > budget:
            break
    return None, rows


def time_to_accuracy(quick: bool) -> dict:
    """Time to reach 0.2 % of the converged speed: myoscale BE/CN against NEURON BE/CN."""
    dxs, dts = (DX_QUICK, DT_QUICK) if quick else (DX_FULL, DT_FULL)
    dt_ref = dts[-2]  # the dt -> 0 limit at each dx: CN at dt_ref and dt_ref/2, Richardson
    h = import_neuron()

    # 1. The converged speed: Richardson in dt at each dx, then in dx (the two finest), of myoscale CN.
    limits = {}
    for dx in dxs:
        cn = _MyoscaleCable(dx, "crank_nicolson")
        limits[dx] = _richardson(cn.run(dt_ref), cn.run(dt_ref / 2), 2.0)
    dx_c, dx_f = dxs[-2], dxs[-1]
    c_star = _richardson(limits[dx_c], limits[dx_f], dx_c / dx_f)
    ref = {"c_star_cm_per_ms": c_star, "dt_limit_per_dx": {str(dx): c for dx, c in limits.items()},
           "from": f"myoscale CN, Richardson in dt (dt {dt_ref:g}, {dt_ref / 2:g}) then in dx ({dx_c:g}, {dx_f:g})"}

    # 2. Each scheme: per dx whose dt -> 0 limit is within the band, the largest dt within it.
    schemes = {"myoscale_be": ("myoscale", "backward_euler"), "myoscale_cn": ("myoscale", "crank_nicolson"),
               "neuron_be": ("neuron", 0), "neuron_cn": ("neuron", 2)}
    results = {name: {"candidates": [], "sweeps": {}} for name in schemes}
    neuron_limits = {}
    for dx in dxs:
        cables = {"myoscale": None, "neuron": None}
        ok = {"myoscale": abs(limits[dx] / c_star - 1.0) <= ACCURACY}
        if h is not None:
            nc = NeuronCable(h, dx)
            neuron_limits[dx] = _richardson(nc.run(dt_ref, 2), nc.run(dt_ref / 2, 2), 2.0)
            ok["neuron"] = abs(neuron_limits[dx] / c_star - 1.0) <= ACCURACY
            cables["neuron"] = nc
        for name, (code, scheme) in schemes.items():
            if code == "neuron" and h is None:
                continue
            if code == "myoscale":
                run = _MyoscaleCable(dx, scheme).run
            else:
                run = (lambda so: (lambda dt: cables["neuron"].run(dt, so)))(scheme)
            cands = results[name]["candidates"]
            budget = 2.0 * min((c["cpu_s"] for c in cands), default=float("inf"))
            hit, rows = _sweep(run, dts, ok[code], c_star, budget)
            results[name]["sweeps"][str(dx)] = rows
            if hit is not None:
                dt, c, _ = hit
                cpu = min(_cpu(lambda: run(dt))[1] for _ in range(3))  # best of three
                cands.append({"dx": dx, "dt": dt, "speed": c, "rel_error": c / c_star - 1.0,
                                                    "cpu_s": cpu})
        if cables["neuron"] is not None:
            cables["neuron"].close()

    figures = {"reference": ref, "accuracy": ACCURACY, "dx_grid": list(dxs), "dt_grid": list(dts)}
    best = {}
    for name, res in results.items():
        if name.startswith("neuron") and h is None:
            continue
        cands = res["candidates"]
        best[name] = min(cands, key=lambda c: c["cpu_s"]) if cands else None
        figures[name] = {"best": best[name], "candidates": cands, "sweeps": res["sweeps"]}
    ratios = {}
    if best.get("myoscale_be") and best.get("myoscale_cn"):
        ratios["myoscale_be_vs_cn_time"] = best["myoscale_be"]["cpu_s"] / best["myoscale_cn"]["cpu_s"]
    if h is not None:
        import neuron

        figures["neuron_version"] = neuron.__version__
        figures["neuron_dt_limit_per_dx"] = {str(dx): c for dx, c in neuron_limits.items()}
        mine = [b for k, b in best.items() if k.startswith("myoscale") and b]
        theirs = [b for k, b in best.items() if k.startswith("neuron") and b]
        if mine and theirs:
            ratios["neuron_best_vs_myoscale_best_time"] = (min(b["cpu_s"] for b in theirs)
                                                           / min(b["cpu_s"] for b in mine))
        for a, b in (("cn", "cn"), ("be", "be")):
            if best.get(f"neuron_{a}") and best.get(f"myoscale_{b}"):
                ratios[f"neuron_{a}_vs_myoscale_{b}_time"] = best[f"neuron_{a}"]["cpu_s"] / best[f"myoscale_{b}"]["cpu_s"]
        neuron_note = (f"NEURON {neuron.__version__} in the same process (psolve, fixed step, one thread; "
                       "secondorder 0 = BE, 2 = CN; exact rates, usetable_hh = 0). ")
    else:
        figures["neuron"] = "skipped: not installed"
        neuron_note = "NEURON not installed (pip install neuron, or the bench extra): skipped NEURON. "
    return {
        "figures": figures,
        "ratios": ratios,
        "notes": "SPEC.md §1.2 cable [0, 3] cm to 12 ms, speed between 1 and 2 cm. Time (CPU seconds, best of "
                 "three) of the cheapest run within 0.2 % of c_star among the dx whose dt -> 0 limit is within "
                 "0.2 %, taking at each dx the largest dt of the grid within 0.2 % (errors move monotonically in "
                 "dt, see the sweeps [dt, rel_error, cpu_s], so finer dt stay within; a sweep stops once a run costs "
                 "twice the scheme's best so far). ratios > 1: myoscale "
                 "faster. " + neuron_note + ("quick: a coarse grid, a smoke test only." if quick else ""),
    }


BENCHMARKS = {
    "hh_cable_node_steps": node_steps,
    "hh_converged_time_to_solution": converged_time_to_solution,
    "hh_time_to_accuracy": time_to_accuracy,
}
