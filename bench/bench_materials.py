"""Material-point throughput: P + tangent A = dP/dF of the active muscle law
(SPEC.md §6.2 + §6.3(c),(d)) and of the Guccione law (§6.3(f)).

C++ (myoscale._core, one thread: points per second per core; also all threads)
against a vectorised NumPy evaluation of the same formulas in the same run.
The NumPy version is also an independent check of the C++ numbers (max
relative difference reported in "figures").
"""
from __future__ import annotations

import numpy as np

from myoscale.mechanics import make_material

from ._common import best_time

# ----------------------------------------------------------------------------- NumPy reference

_I = np.eye(3)


def _kinematics(F):
    J = np.linalg.det(F)
    C = np.einsum("pki,pkj->pij", F, F)
    Ci = np.linalg.inv(C)
    Fit = F @ Ci
    return J, C, Ci, Fit


def _odot_pushed(coef, FXFt, Y, FX, FY):
    """coef · ½[(FXFᵀ)_ik Y_JL + (FX)_iL (FY)_kJ] as (n, 3, 3, 3, 3)."""
    c = 0.5 * coef[:, None, None, None, None]
    return c * (np.einsum("pik,pJL->piJkL", FXFt, Y) + np.einsum("piL,pkJ->piJkL", FX, FY))


def _blemker_curves(s, alpha, p):
    fa = np.zeros_like(s)
    dfa = np.zeros_like(s)
    m1 = (s > 0.4) & (s <= 0.6)
    m2 = (s > 0.6) & (s < 1.4)
    m3 = (s >= 1.4) & (s < 1.6)
    fa[m1], dfa[m1] = 9 * (s[m1] - 0.4) ** 2, 18 * (s[m1] - 0.4)
    fa[m2], dfa[m2] = 1 - 4 * (1 - s[m2]) ** 2, 8 * (1 - s[m2])
    fa[m3], dfa[m3] = 9 * (s[m3] - 1.6) ** 2, 18 * (s[m3] - 1.6)
    e_lin = np.exp(p["P2"] * (p["s_lin"] - 1))
    P3 = p["P1"] * p["P2"] * e_lin
    P4 = p["P1"] * (e_lin - 1) - P3 * p["s_lin"]
    e = np.exp(p["P2"] * (np.minimum(s, p["s_lin"]) - 1))
    fp = np.where(s <= 1, 0.0, np.where(s < p["s_lin"], p["P1"] * (e - 1), P3 * s + P4))
    dfp = np.where(s <= 1, 0.0, np.where(s < p["s_lin"], p["P1"] * p["P2"] * e, P3))
    return alpha * fa + fp, alpha * dfa + dfp


def numpy_blemker(F, N, alpha, p):
    """P (n,3,3) and A (n,3,3,3,3) of the active muscle law by the §6.2 formulas."""
    J, C, Ci, Fit = _kinematics(F)
    M = np.einsum("pi,pj->pij", N, N)
    aN = np.einsum("pij,pj->pi", F, N)
    I1 = np.trace(C, axis1=1, axis2=2)
    I2 = 0.5 * (I1**2 - np.einsum("pij,pji->p", C, C))
    I4 = np.einsum("pi,pij,pj->p", N, C, N)
    J23 = J ** (-2 / 3)
    J43 = J23**2
    Ib1, Ib2, Ib4 = J23 * I1, J43 * I2, J23 * I4
    x, y = Ib1 - 3, Ib2 - 3
    W1 = p["C10"] + 2 * p["C20"] * x + p["C11"] * y
    W2 = p["C01"] + p["C11"] * x + 2 * p["C02"] * y
    lb = np.sqrt(Ib4)
    lo, sm = p["lambda_ofl"], p["sigma_max"]
    f, df = _blemker_curves(lb / lo, alpha, p)
    W4 = sm * f / (2 * lo * lb)
    W44 = (sm * df / lo**2 - sm * f / (lo * lb)) / (4 * lb**2)
    K = p["K"]
    pr = K * (J - 1)
    pt = pr + J * K
    n = F.shape[0]
    zero = np.zeros(n)
    # basis {I, C, C⁻¹, N⊗N}
    d = np.stack([np.stack([J23, zero, -Ib1 / 3, zero], 1),
                  np.stack([J43 * I1, -J43, -2 * Ib2 / 3, zero], 1),
                  np.stack([zero, zero, -Ib4 / 3, J23], 1)], 1)  # (n, 3, 4)
    Wd = np.stack([W1, W2, W4], 1)
    s = 2 * np.einsum("pa,pax->px", Wd, d)
    s[:, 2] += J * pr
    FX = np.stack([F, F @ C, Fit, np.einsum("pi,pj->pij", aN, N)], 1)  # (n, 4, 3, 3)
    S = (s[:, 0, None, None] * _I + s[:, 1, None, None] * C + s[:, 2, None, None] * Ci + s[:, 3, None, None] * M)
    P = np.einsum("px,pxij->pij", s, FX)
    Wdd = np.zeros((n, 3, 3))
    Wdd[:, 0, 0] = 2 * p["C20"]
    Wdd[:, 0, 1] = Wdd[:, 1, 0] = p["C11"]
    Wdd[:, 1, 1] = 2 * p["C02"]
    Wdd[:, 2, 2] = W44
    a = 4 * np.einsum("pab,pax,pby->pxy", Wdd, d, d)
    c1, c2, c4 = 4 * W1, 4 * W2, 4 * W4
    a[:, 2, 2] += J * pt + c1 * Ib1 / 9 + c2 * 4 * Ib2 / 9 + c4 * Ib4 / 9
    g = c2 * 2 * J43 / 3
    for (u, w, val) in [(0, 2, -c1 * J23 / 3 - g * I1), (1, 2, g), (3, 2, -c4 * J23 / 3)]:
        a[:, u, w] += val
        a[:, w, u] += val
    a[:, 0, 0] += c2 * J43
    b_CiCi = -2 * J * pr + c1 * Ib1 / 3 + c2 * 2 * Ib2 / 3 + c4 * Ib4 / 3
    b_II = -c2 * J43
    A = np.einsum("pxiJ,pxy,pykL->piJkL", FX, a, FX, optimize=True)
    A += _odot_pushed(b_CiCi, np.broadcast_to(_I, F.shape), Ci, Fit, Fit)
    A += _odot_pushed(b_II, F @ F.transpose(0, 2, 1), np.broadcast_to(_I, F.shape), F, F)
    A += np.einsum("ik,pJL->piJkL", _I, S)
    return P, A


def numpy_guccione(F, N, p):
    """P and A of the Guccione law (frame-free form of §6.3(f))."""
    J, C, Ci, Fit = _kinematics(F)
    E = 0.5 * (C - _I)
    Ef = np.einsum("pij,pj->pi", E, N)
    Eff = np.einsum("pi,pi->p", N, Ef)
    bf, bt, bfs, Cg, K = p["b_f"], p["b_t"], p["b_fs"], p["C_g"], p["K"]
    c1, c2 = bfs - bt, bf - 2 * bfs + bt
    Q = bt * np.einsum("pij,pij->p", E, E) + 2 * c1 * np.einsum("pi,pi->p", Ef, Ef) + c2 * Eff**2
    M = np.einsum("pi,pj->pij", N, N)
    G = bt * E + c1 * (np.einsum("pi,pj->pij", N, Ef) + np.einsum("pi,pj->pij", Ef, N)) + c2 * Eff[:, None, None] * M
    ce = Cg * np.exp(Q)
    pr = K * (J - 1)
    pt = pr + J * K
    S = ce[:, None, None] * G + (J * pr)[:, None, None] * Ci
    P = F @ S
    a = np.einsum("pij,pj->pi", F, N)
    FM = np.einsum("pi,pj->pij", a, N)
    FG = F @ G
    b = F @ F.transpose(0, 2, 1)
    Ib = np.broadcast_to(_I, F.shape)
    A = 2 * ce[:, None, None, None, None] * np.einsum("piJ,pkL->piJkL", FG, FG)
    A += _odot_pushed(ce * bt, b, Ib, F, F)
    A += _odot_pushed(ce * c1, np.einsum("pi,pk->pik", a, a), Ib, FM, F)
    A += _odot_pushed(ce * c1, b, M, F, FM)
    A += (ce * c2)[:, None, None, None, None] * np.einsum("piJ,pkL->piJkL", FM, FM)
    A += (J * pt)[:, None, None, None, None] * np.einsum("piJ,pkL->piJkL", Fit, Fit)
    A += _odot_pushed(-2 * J * pr, Ib, Ci, Fit, Fit)
    A += np.einsum("ik,pJL->piJkL", _I, S)
    return P, A


# ----------------------------------------------------------------------------- benchmark


def _points(n, rng):
    F = np.eye(3) + rng.uniform(-0.15, 0.15, (n, 3, 3))
    F[np.linalg.det(F) <= 0.3] = np.eye(3)
    N = rng.normal(size=(n, 3))
    N /= np.linalg.norm(N, axis=1)[:, None]
    return F, N, rng.uniform(0, 1, n)


CHUNK = 4096  # points per call: outputs (~3 MB) stay in reused heap memory, as in an assembly loop


def _chunked(fn, n):
    def run():
        for a in range(0, n, CHUNK):
            fn(slice(a, min(a + CHUNK, n)))
    return run


def _throughput(name, quick):
    n = 16_384 if quick else 262_144
    n_np = 8_192 if quick else 32_768  # NumPy needs (chunk, 81)-sized temporaries per term
    rng = np.random.default_rng(1)
    F, N, alpha = _points(n, rng)
    m = make_material(name)
    repeat = 3 if quick else 7

    def cpp(threads):
        return _chunked(lambda s: m.evaluate(F[s], N[s], alpha[s], tangent=True, threads=threads, extras=False), n)

    if m.law == "guccione":
        ref = lambda s: numpy_guccione(F[s], N[s], m.parameters)  # noqa: E731
    else:
        ref = lambda s: numpy_blemker(F[s], N[s], alpha[s], m.parameters)  # noqa: E731
    # The machine is shared: interleave the C++ and NumPy timings and keep the best
    # of each, so a load change cannot favour one side of the ratio.
    t1 = tnp = float("inf")
    for _ in range(repeat):
        t1 = min(t1, best_time(cpp(1), 1))
        tnp = min(tnp, best_time(_chunked(ref, n_np), 1))
    tall = best_time(cpp(None), repeat)
    t_one_call = best_time(lambda: m.evaluate(F, N, alpha, tangent=True, threads=1, extras=False), 2)

    check = slice(0, 2000)
    Pn, An = ref(check)
    r = m.evaluate(F[check], N[check], alpha[check])
    diff_P = float(np.abs(r.P - Pn).max() / np.abs(Pn).max())
    diff_A = float(np.abs(r.A - An).max() / np.abs(An).max())
    if max(diff_P, diff_A) > 1e-10:
        raise AssertionError(f"C++ and NumPy disagree for {name}: P {diff_P:.2e}, A {diff_A:.2e}")
    cpp_rate, np_rate = n / t1, n_np / tnp
    return {
        "figures": {
            "points": n,
            "numpy_points": n_np,
            "chunk_points": CHUNK,
            "cpp_points_per_s_per_core": cpp_rate,
            "cpp_points_per_s_all_threads": n / tall,
            "cpp_points_per_s_per_core_one_call_fresh_outputs": n / t_one_call,
            "numpy_points_per_s": np_rate,
            "max_rel_diff_P_cpp_vs_numpy": diff_P,
            "max_rel_diff_A_cpp_vs_numpy": diff_A,
            "output_bytes_per_point": 8 * (9 + 81),
            "input_bytes_per_point": 8 * (9 + 3 + 1),
        },
        "ratios": {"cpp_1thread_vs_numpy": cpp_rate / np_rate},
        "notes": f"{name}: P + A (9 + 81 entries) per point, in calls of {CHUNK} points; C++ on 1 thread "
        "vs vectorised NumPy of the same SPEC.md 6.2/6.3 formulas (target ratio >= 10). The one-call figure "
        "includes first-touch page faults of freshly allocated outputs (720 B/point).",
    }


def active_muscle(quick: bool) -> dict:
    return _throughput("blemker_muscle", quick)


def guccione(quick: bool) -> dict:
    return _throughput("guccione", quick)


BENCHMARKS = {"materials_active_muscle": active_muscle, "materials_guccione": guccione}
