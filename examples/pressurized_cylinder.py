"""Thick-walled cylinder under internal follower pressure against the incompressible analytic
solution (SPEC.md §8 follower loads; issue 5's pressure verification).

What it shows
    A plane-strain tube, reference radii A = 1 and B = 2 cm, of nearly
    incompressible neo-Hookean material (Mooney-Rivlin C10 = mu/2, C01 = 0,
    mu = 1 N/cm^2, K = 1e3 mu) inflated by an internal pressure ramped to
    p = 0.28 mu. Only a quarter annulus is modelled: polar-grid RK nodes in two
    z layers with Voronoi SCNI cells (d = 2), symmetry rollers on x = 0 and
    y = 0, u_z = 0 on both z faces.

    * The follower pressure (myoscale.mechanics.Pressure) acts on the current
      inner wall, f = -p cof(F) N dA0. The incompressible analytic solution
      (r^2 = R^2 + a^2 - A^2) gives p(a) = mu [ln(B/A) - ln(b/a) +
      (c/2)(1/a^2 - 1/b^2)], c = a^2 - A^2, b^2 = B^2 + c, solved for the
      inner radius a with scipy's brentq at every load step. At p = 0.28 mu
      the inner radius grows by 25.5 % (the linear theory says 18.7 %); the RK
      inner-wall displacement u_r(A) is within 0.5 % of it (issue 5: 2 %).
    * For contrast, the same pressure as a dead load (Traction p e_R on the
      reference wall, per reference area): the true pressure on the stretched
      wall is only p A / a, so the tube inflates less; its analytic value
      solves p(a) = p A / a.
    * The Cauchy stresses of the SCNI cells through the wall against the
      analytic sigma_rr(r) = -p + mu [ln(R/A) - ln(r/a) + (c/2)(1/a^2 -
      1/r^2)] and sigma_thth - sigma_rr = mu (lam^2 - lam^-2), lam = r/R. The
      stress difference (the deviatoric part) follows the analytic curve; the
      mean stress K (J - 1) does not: at K = 1e3 mu a volume error of 1e-4
      is 0.1 mu, and the cells' J alternates from one ring of nodes to the
      next, so sigma_rr and sigma_thth oscillate radially by several tenths
      of mu about the analytic values (nodal integration of a nearly
      incompressible solid; the displacements are not affected).

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/pressurized_cylinder.py                        # writes myoscale-out/pressurized_cylinder/
    python examples/pressurized_cylinder.py --small --out /tmp/x   # the test suite's 8 x 13 nodes (what the test runs)

Output: ``pressurized_cylinder.png`` (deformed quarter annulus coloured by the
radial displacement; p against u_r(A) for follower and dead load, RK and
analytic; stresses through the wall) and ``pressurized_cylinder.json`` (the
numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from scipy.optimize import brentq

from myoscale.mechanics import MechanicsModel, NewtonOptions, Pressure, Traction, make_material, roller
from myoscale.meshfree import PolytopeDomain, scattered_nodes, voronoi_cells

NAME = "pressurized_cylinder"

A, B = 1.0, 2.0                  # reference inner and outer radii (cm)
MU = 1.0                         # shear modulus (N/cm^2)
BULK = 1e3 * MU                  # K >= 1e3 mu: nearly incompressible (issue 5)
P_MAX = 0.28 * MU                # final internal pressure (N/cm^2)
DILATION = 2.0
FULL = dict(n_r=11, n_theta=17, load_steps=8)
SMALL = dict(n_r=8, n_theta=13, load_steps=4)   # tests/python/test_mechanics_pressure.py
TOLERANCE = 0.02                 # issue 5: inner-radius displacement within 2 %
TOL = 1e-9                       # geometric tolerance for the boundary selections


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="8 x 13 nodes, 4 load steps (the test runs this)")
    p.add_argument("--threads", type=int, default=2, help="threads for assembly (default 2)")
    return p.parse_args(argv)


# ----------------------------------------------------------------------------- analytic solution
def analytic_pressure(a, mu=MU):
    """Internal (true) pressure of the incompressible plane-strain neo-Hookean tube with deformed
    inner radius a: p = int_a^b (sigma_thth - sigma_rr)/r dr."""
    c = a * a - A * A
    b = np.sqrt(B * B + c)
    return mu * (np.log(B / A) - np.log(b / a) + 0.5 * c * (1.0 / a**2 - 1.0 / b**2))


def analytic_inner_radius(p, dead=False):
    """Deformed inner radius a for the follower pressure p, or for a dead load p per reference
    area (true pressure p A / a on the current wall)."""
    return brentq(lambda a: analytic_pressure(a) - (p * A / a if dead else p), A, 50.0 * A, xtol=1e-14)


def analytic_stresses(r, a, p):
    """sigma_rr, sigma_thth (N/cm^2) at current radius r for inner radius a and pressure p."""
    c = a * a - A * A
    R = np.sqrt(r * r - c)
    lam2 = (r / R) ** 2
    s_rr = -p + MU * (np.log(R / A) - np.log(r / a) + 0.5 * c * (1.0 / a**2 - 1.0 / r**2))
    return s_rr, s_rr + MU * (lam2 - 1.0 / lam2)


# ----------------------------------------------------------------------------- discretization
def quarter_annulus(n_r, n_theta, h):
    """Polar-grid nodes in two layers z = 0, h and the quarter annulus as convex sector pieces
    (inner and outer boundaries are the polygons through the boundary nodes)."""
    r = np.linspace(A, B, n_r)
    th = np.linspace(0.0, 0.5 * np.pi, n_theta)
    R, T, Z = np.meshgrid(r, th, [0.0, h], indexing="ij")
    x = np.stack([R * np.cos(T), R * np.sin(T), Z], axis=-1).reshape(-1, 3)
    x[np.abs(x) < 1e-14] = 0.0
    return x, PolytopeDomain.annular_sector(A, B, th, h)


def symmetry_conditions(h):
    return [roller(lambda q: np.abs(q[:, 0]) < TOL, "x", name="x0"),
            roller(lambda q: np.abs(q[:, 1]) < TOL, "y", name="y0"),
            roller(lambda q: (np.abs(q[:, 2]) < TOL) | (np.abs(q[:, 2] - h) < TOL), "z", name="z")]


def inner_wall(h):
    """The inner polygon's faces (not the z faces of the inner cells)."""
    def where(xq):
        rq = np.hypot(xq[:, 0], xq[:, 1])
        return (rq <= A * (1 + TOL)) & (xq[:, 2] > TOL) & (xq[:, 2] < h - TOL)
    return where


def outward_radial(p):
    """Dead traction p e_R (per reference area) at the reference face points: pushes the wall out."""
    def value(xq):
        e = np.zeros_like(xq)
        e[:, :2] = xq[:, :2] / np.hypot(xq[:, 0], xq[:, 1])[:, None]
        return p * e
    return value


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    size = SMALL if args.small else FULL
    n_r, n_theta, steps = size["n_r"], size["n_theta"], size["load_steps"]

    # 1. Nodes on a polar grid (two z layers one radial spacing apart) and Voronoi SCNI cells.
    h = (B - A) / (n_r - 1)
    x, domain = quarter_annulus(n_r, n_theta, h)
    nodes = scattered_nodes(x, dilation=DILATION)
    cells = voronoi_cells(nodes, domain)
    material = make_material("mooney_rivlin", {"C10": 0.5 * MU, "C01": 0.0, "K": BULK})
    model = MechanicsModel(nodes, material, cells=cells, threads=args.threads)

    # 2. Follower pressure on the inner wall, ramped in `steps` load steps (Newton, SPEC.md §8).
    options = NewtonOptions(load_steps=steps, threads=args.threads)
    t_solve = time.perf_counter()
    follower = model.solve(symmetry_conditions(h), pressures=[Pressure(inner_wall(h), P_MAX)], options=options)
    t_follower = time.perf_counter() - t_solve
    if not follower.converged:
        raise RuntimeError(f"{NAME}: follower-pressure Newton failed: {follower.message}")

    # 3. The inner-wall radial displacement u_r(A) (mean over the inner nodes) at every load step.
    on_inner = np.isclose(np.hypot(x[:, 0], x[:, 1]), A)
    xi = x[on_inner]
    psi_inner = model.rk.shape_functions(xi, gradients=False).psi
    e_r = xi[:, :2] / np.hypot(xi[:, 0], xi[:, 1])[:, None]

    def inner_ur(states):
        return np.array([float(np.mean(np.einsum("ij,ij->i", (psi_inner @ u)[:, :2], e_r))) for u in states])

    p_steps = P_MAX * np.asarray(follower.step_loads)
    ur_follower = inner_ur(follower.states)
    ur_follower_exact = np.array([analytic_inner_radius(p) - A for p in p_steps])
    err_follower = ur_follower / ur_follower_exact - 1.0
    u_final = psi_inner @ follower.states[-1]
    ur_final_nodes = np.einsum("ij,ij->i", u_final[:, :2], e_r)

    # 4. The same pressure as a dead load on the reference wall, for contrast.
    t_solve = time.perf_counter()
    dead = model.solve(symmetry_conditions(h), tractions=[Traction(inner_wall(h), outward_radial(P_MAX))],
                       options=options)
    t_dead = time.perf_counter() - t_solve
    if not dead.converged:
        raise RuntimeError(f"{NAME}: dead-load Newton failed: {dead.message}")
    ur_dead = inner_ur(dead.states)
    ur_dead_exact = np.array([analytic_inner_radius(p, dead=True) - A for p in P_MAX * np.asarray(dead.step_loads)])
    err_dead = ur_dead / ur_dead_exact - 1.0

    # 5. Cauchy stresses of the cells (one Voronoi cell per node) at the final follower pressure,
    #    in polar components at the node's deformed radius (the deformation keeps the angle).
    sigma = follower.cauchy_stress(-1)
    theta = np.arctan2(x[:, 1], x[:, 0])
    er = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=1)
    et = np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=1)
    s_rr = np.einsum("ni,nij,nj->n", er, sigma, er)
    s_tt = np.einsum("ni,nij,nj->n", et, sigma, et)
    x_def = x + model.rk.shape_functions(x, gradients=False).psi @ follower.states[-1]
    r_def = np.hypot(x_def[:, 0], x_def[:, 1])
    a_final = A + ur_follower_exact[-1]
    s_rr_exact, s_tt_exact = analytic_stresses(r_def, a_final, P_MAX)
    u_r_nodes = r_def - np.hypot(x[:, 0], x[:, 1])
    diff_err = (s_tt - s_rr) - (s_tt_exact - s_rr_exact)

    result = {
        "n_nodes": int(nodes.n_nodes),
        "n_r": int(n_r),
        "n_theta": int(n_theta),
        "load_steps": int(steps),
        "shear_modulus": MU,
        "bulk_modulus": BULK,
        "bulk_over_shear": BULK / MU,
        "p_final": float(P_MAX),
        "pressures": p_steps.tolist(),
        "ur_follower": ur_follower.tolist(),
        "ur_follower_analytic": ur_follower_exact.tolist(),
        "ur_follower_error_pct": (100 * err_follower).tolist(),
        "ur_final": float(ur_follower[-1]),
        "ur_final_min": float(ur_final_nodes.min()),
        "ur_final_max": float(ur_final_nodes.max()),
        "ur_final_analytic": float(ur_follower_exact[-1]),
        "ur_final_error_pct": float(100 * err_follower[-1]),
        "ur_linear_incompressible": float(P_MAX * A * B**2 / (2 * MU * (B**2 - A**2))),
        "ur_dead": ur_dead.tolist(),
        "ur_dead_analytic": ur_dead_exact.tolist(),
        "ur_dead_final": float(ur_dead[-1]),
        "ur_dead_final_analytic": float(ur_dead_exact[-1]),
        "ur_dead_final_error_pct": float(100 * err_dead[-1]),
        "stress_difference_rms_error": float(np.sqrt(np.mean(diff_err ** 2))),
        "stress_difference_inner_analytic": float(np.diff(analytic_stresses(np.array([a_final]), a_final,
                                                                              P_MAX), axis=0)[0, 0]),
        "stress_difference_inner_mean": float((s_tt - s_rr)[on_inner].mean()),
        "radial_stress_max_deviation": float(np.abs(s_rr - s_rr_exact).max()),
        "reaction_x0": float(follower.reactions["x0"][-1][0]),
        "follower_newton_iterations": follower.step_iterations.tolist(),
        "dead_newton_iterations": dead.step_iterations.tolist(),
        "follower_linear_backend": follower.linear_backend,
        "dead_linear_backend": dead.linear_backend,
        "follower_seconds": float(t_follower),
        "dead_seconds": float(t_dead),
        "within_tolerance": bool(abs(err_follower[-1]) <= TOLERANCE),
        "small": bool(args.small),
    }

    # 6. Plot and write the numbers.
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, x, x_def, u_r_nodes, n_r, n_theta, result, r_def, s_rr, s_tt, a_final)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §8 (follower loads); issue 5 thick-walled cylinder",
                   "units": "lengths cm, stresses and pressures N/cm^2", **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0

    print(f"{NAME}: {nodes.n_nodes} nodes ({n_r} x {n_theta} x 2), K = {BULK / MU:g} mu, "
          f"p to {P_MAX:g} mu in {steps} load steps")
    print("     p/mu   u_r(A) RK   analytic   err %")
    for p, u, ue, e in zip(p_steps, ur_follower, ur_follower_exact, err_follower):
        print(f"  {p:7.3f}   {u:.5f}    {ue:.5f}   {100 * e:+5.2f}")
    print(f"  follower pressure at p = {P_MAX:g}: u_r(A) = {ur_follower[-1]:.5f} vs {ur_follower_exact[-1]:.5f} "
          f"({100 * err_follower[-1]:+.2f} %; linear theory {result['ur_linear_incompressible']:.4f}), "
          f"{t_follower:.1f} s")
    print(f"  dead load (reference wall): u_r(A) = {ur_dead[-1]:.5f} vs {ur_dead_exact[-1]:.5f} "
          f"({100 * err_dead[-1]:+.2f} %), {t_dead:.1f} s")
    print(f"  cells: sigma_thth - sigma_rr at the inner wall {result['stress_difference_inner_mean']:.4f} "
          f"(analytic {result['stress_difference_inner_analytic']:.4f}), rms error "
          f"{result['stress_difference_rms_error']:.4f}; sigma_rr off by up to "
          f"{result['radial_stress_max_deviation']:.3f} N/cm^2 (mean-stress oscillation)")
    print(f"  wrote {png} and {NAME}.json in {result['seconds']:.2f} s")
    return result


def _plot(path, x, x_def, u_r, n_r, n_theta, res, r_def, s_rr, s_tt, a_final):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(15, 4.8))
    fig.subplots_adjust(left=0.05, right=0.98, top=0.91, bottom=0.11, wspace=0.28)  # fixed layout: fast
    # (a) the z = 0 layer of the polar grid, deformed, as triangles coloured by u_r.
    layer = np.arange(x.shape[0]).reshape(n_r, n_theta, 2)[:, :, 0]
    q = layer[:-1, :-1].ravel(), layer[1:, :-1].ravel(), layer[1:, 1:].ravel(), layer[:-1, 1:].ravel()
    tris = np.concatenate([np.stack([q[0], q[1], q[2]], 1), np.stack([q[0], q[2], q[3]], 1)])
    tri = Triangulation(x_def[:, 0], x_def[:, 1], tris)
    pc = ax1.tripcolor(tri, u_r, shading="gouraud", cmap="viridis")
    fig.colorbar(pc, ax=ax1, label="radial displacement u_r (cm)", shrink=0.9)
    t = np.linspace(0.0, 0.5 * np.pi, 100)
    for rad in (A, B):
        ax1.plot(rad * np.cos(t), rad * np.sin(t), "k--", lw=0.8)
    ax1.plot([A, B], [0, 0], "k--", lw=0.8)
    ax1.plot([0, 0], [A, B], "k--", lw=0.8, label="reference")
    ax1.plot(x_def[layer.ravel(), 0], x_def[layer.ravel(), 1], "k.", ms=2, label="RK nodes (deformed)")
    ax1.set_aspect("equal")
    ax1.set(xlabel="x (cm)", ylabel="y (cm)", title=f"Deformed quarter annulus, p = {res['p_final']:g} mu")
    ax1.legend(loc="upper right", fontsize=7)
    # (b) pressure against inner-wall displacement.
    a = np.linspace(A, A + 1.15 * max(res["ur_final_analytic"], 0.05), 200)
    ax2.plot(a - A, analytic_pressure(a), "k-", label="follower, incompressible analytic")
    ax2.plot(a - A, analytic_pressure(a) * a / A, "k:", label="dead load, incompressible analytic")
    ax2.plot(res["ur_linear_incompressible"] * np.array([0, 1.15]), res["p_final"] * np.array([0, 1.15]),
             color="0.6", lw=0.8, label="linear (small strain)")
    p_steps = np.r_[0.0, res["pressures"]]
    ax2.plot(np.r_[0.0, res["ur_follower"]], p_steps, "o", color="C0", label="follower, RK")
    ax2.plot(np.r_[0.0, res["ur_dead"]], p_steps, "s", mfc="none", color="C3", label="dead load, RK")
    ax2.set(xlabel="inner-wall displacement u_r(A) (cm)", ylabel="p (N/cm^2)",
            title=f"p - u_r(A): error {res['ur_final_error_pct']:+.2f} % at p = {res['p_final']:g}",
            ylim=(0, 1.15 * res["p_final"]))
    ax2.grid(alpha=0.3)
    ax2.legend(loc="lower right", fontsize=8)
    # (c) stresses through the wall: the difference is accurate, the mean stress oscillates.
    rr = np.linspace(a_final, np.sqrt(B * B + a_final**2 - A * A), 200)
    srr, stt = analytic_stresses(rr, a_final, res["p_final"])
    ax3.plot(rr, stt - srr, "k-", label="sigma_thth - sigma_rr, analytic")
    ax3.plot(rr, srr, "k--", label="sigma_rr, analytic")
    ax3.plot(r_def, s_tt - s_rr, "o", color="C1", ms=3, label="sigma_thth - sigma_rr, SCNI cells")
    ax3.plot(r_def, s_rr, ".", color="C2", ms=4, label="sigma_rr, SCNI cells (K (J - 1) oscillates)")
    ax3.set(xlabel="current radius r (cm)", ylabel="Cauchy stress (N/cm^2)",
            title=f"Stresses through the wall, p = {res['p_final']:g} mu", ylim=(-1.6, 1.1))
    ax3.grid(alpha=0.3)
    ax3.legend(loc="lower right", fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
