"""Two scales connected (FE²-style): a macroscopic bar whose material points are RVEs (SPEC.md §10).

What it shows
    A bar along the fibre direction e3 made of M macroscopic elements in series, each element's
    material an RVE of the honeycomb microstructure (§9.4) with its own CT wall class (a
    stiffness gradient from thin to thick walls along the bar, CT of eq 6.7, passive §6.3
    muscle). Each element deforms in the family F(λ) = diag(λ^-1/2, λ^-1/2, λ) (isochoric
    uniaxial stretch along the fibre; myoscale.rve.uniaxial_fibre_stretch); the bar is
    stretched to a total length (1 + e) L. Equilibrium: the nominal axial stress P̄33(λ_e) is
    the same in every element and sum λ_e L_e = (1 + e) L. The macroscopic Newton iteration on
    the element stretches and the common stress uses, at every iterate, the RVE's homogenised
    P̄ and its consistent tangent dP̄33/dλ = A^h : dF/dλ (the nine χ problems on one factor) --
    both from :class:`myoscale.rve.HomogenizedMaterial`, evaluated on demand in parallel over
    the elements (2 workers) with a cache: FE² with a 1D macroscopic model. Expected: quadratic
    convergence of the macroscopic Newton (the tangent is exact), and the thin-walled (softer)
    elements stretch most.

Run it (from the repository root, after ``pip install .``, or with
``PYTHONPATH=python`` in a developer build)::

    python examples/rve_fe2_bar.py                        # writes myoscale-out/rve_fe2_bar/
    python examples/rve_fe2_bar.py --small --out /tmp/x   # fast settings (what the test runs)

Output: ``rve_fe2_bar.png`` (element stretches and the macroscopic Newton residuals) and
``rve_fe2_bar.json`` (the numbers, the RVE evaluations and their cost).
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from myoscale import rve

NAME = "rve_fe2_bar"
WALLS = (0.015, 0.03, 0.05)     # thin, medium, thick (§9.4 t): one RVE per element, along the bar
STRAIN = 0.08                   # total engineering strain of the bar


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", default=os.path.join("myoscale-out", NAME), help="output folder (created)")
    p.add_argument("--small", action="store_true", help="5 x 5 x 2-node RVEs instead of 33 x 33 x 4 (the test)")
    return p.parse_args(argv)


def main(argv=None) -> dict:
    args = parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    n, layers = (5, 2) if args.small else (33, 4)

    # 1. The macroscopic points: one RVE (and its on-demand homogenised material) per element.
    mats = [rve.HomogenizedMaterial(rve.RVE.honeycomb(n, layers, t, ct="ct_eq67", fibre="muscle_matrix_sec6_3"),
                                    workers=1) for t in WALLS]
    M = len(mats)
    length = np.full(M, 1.0 / M)          # element lengths (cm), total L = 1
    target = (1.0 + STRAIN) * length.sum()

    # 2. Macroscopic Newton on (λ_1..λ_M, P): r_e = P̄33(λ_e) - P = 0, r_M = sum λ_e L_e - (1 + e) L = 0.
    lam, P = np.full(M, 1.0 + STRAIN), 0.0
    dF = lambda l: np.diag([-0.5 * l ** -1.5, -0.5 * l ** -1.5, 1.0]).ravel()  # noqa: E731
    residuals, t_rve = [], 0.0
    for it in range(12):
        t1 = time.perf_counter()
        # the elements' RVEs at their current stretches (each material solves its own RVE)
        evals = [m.evaluate(rve.uniaxial_fibre_stretch(l)[0]) for m, l in zip(mats, lam)]
        t_rve += time.perf_counter() - t1
        p33 = np.array([e[0][2, 2] for e in evals])
        k = np.array([(e[1] @ dF(l)).reshape(3, 3)[2, 2] for e, l in zip(evals, lam)])  # dP̄33/dλ from A^h
        r = np.concatenate([p33 - P, [lam @ length - target]])
        residuals.append(float(np.max(np.abs(r[:M])) / max(abs(P), 1e-12)) if it else float(np.max(np.abs(r))))
        if np.max(np.abs(r[:M])) <= 1e-9 * max(np.max(np.abs(p33)), 1e-12) and abs(r[M]) <= 1e-12:
            break
        J = np.zeros((M + 1, M + 1))
        J[np.arange(M), np.arange(M)] = k
        J[:M, M] = -1.0
        J[M, :M] = length
        step = np.linalg.solve(J, -r)
        lam, P = lam + step[:M], P + step[M]

    # 3. The answer: equal stresses, the softer (thin-walled) element stretched most.
    result = {"element_walls": list(WALLS), "element_stretch": lam.tolist(), "axial_stress": float(P),
              "newton_iterations": it, "residuals": residuals,
              "rve_evaluations": int(sum(m.evaluations for m in mats)), "rve_nodes": int(mats[0].rve.n_nodes),
              "rve_seconds": t_rve, "small": bool(args.small)}
    png = os.path.join(args.out, NAME + ".png")
    _plot(png, lam, residuals)
    with open(os.path.join(args.out, NAME + ".json"), "w") as fh:
        json.dump({"spec": "SPEC.md §10 (FE²-style use of the homogenised material)", "units": "N/cm^2, cm",
                   **result}, fh, indent=2)
    result["seconds"] = time.perf_counter() - t0
    print(f"{NAME}: {M} elements (walls {WALLS}), strain {STRAIN:g}: stretches "
          + ", ".join(f"{x:.5f}" for x in lam) + f", stress {P:.5f} N/cm^2 after {it} Newton iterations")
    print(f"  {result['rve_evaluations']} RVE evaluations ({result['rve_nodes']} nodes each) in {t_rve:.1f} s; "
          f"wrote {png} and {NAME}.json in {result['seconds']:.1f} s")
    return result


def _plot(path, lam, residuals):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.6))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.15, wspace=0.3)
    ax1.bar(range(len(lam)), lam, tick_label=["thin", "medium", "thick"][: len(lam)])
    ax1.set(ylim=(1.0, max(lam) * 1.01), ylabel="element stretch λ", title="bar of RVE material points")
    ax2.semilogy(range(len(residuals)), np.maximum(residuals, 1e-17), "o-")
    ax2.set(xlabel="macroscopic Newton iteration", ylabel="relative residual", title="exact A^h: quadratic")
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    main()
