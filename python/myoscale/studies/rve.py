"""The RVE studies of SPEC.md §10 (dissertation §6.2-6.3) and their sweeps on Dask.

Case functions (module level, so that Dask can ship them to worker processes):

* :func:`two_step_case` -- the two-step loading of the ageing study (§6.2): honeycomb RVE,
  CT from Table 6-1, fibre phase Table 6-2 + Blemker term (N = e3). Step 1: the end slices
  z = 0 and z = 1 fixed while α rises 0 -> 1 in ``activation_steps``. Step 2 (α = 1): the z = 0
  plane a roller (u_z = 0), the corner node at (0, 0, 0) held in x and y and the node at
  (1, 0, 0) in y (one fixed corner alone leaves the rotation about e3 free: an addition to
  SPEC.md's text), the z = 1 plane with u_z = λ - 1 and free in-plane motion; λ runs from 1 to
  ``stretch_min`` (concentric) and from 1 to ``stretch_max`` (eccentric) in steps of
  ``stretch_step`` (SPEC: 0.01), each solve started from the previous one. Output: the axial reaction force on the z = 1 slice (N; positive = tension) against λ.
* :func:`compression_case` -- eq 6.11: F0 = diag(1/λ, 1, λ) (case 1, along the fibre; P̄33)
  or diag(λ, 1, 1/λ) (case 2, across; P̄11), passive fibre phase (§6.3 muscle, K = 500),
  CT eq 6.7 or the asymmetric law eq 6.8, affine BC on the whole boundary (F22 = 1).

Studies (each a function returning {case name: result} and the runner kind ``rve``):
:func:`ct_stiffness_study` (soft / medium / stiff), :func:`sigma_max_study` (20 / 30 / 40),
:func:`ct_thickness_study` (thin / medium / thick walls), :func:`ageing_study` (Table 6-3:
young / medium / old = σ_max 30 / 25 / 20, CT soft / medium / stiff, thin / medium / thick),
:func:`compression_study` (eq 6.11: the two cases x the two CT laws).

:func:`sweep` runs the cases on Dask (dask.distributed: a local cluster of ``workers``
processes with one thread each by default, or the scheduler at ``scheduler``), or serially
when ``scheduler="serial"`` or Dask is not installed (a note, not an error, unless a scheduler
address was requested). Every case runs with threads = 1, from zero, so a Dask sweep equals
the serial one (to 1e-12 relative; in practice bit for bit). With a ``folder``, each finished
case is written at once to ``folder/cases/<name>.json`` (atomically), and a re-run reuses the
files whose stored parameters match, so after a failure only the missing cases are redone.

Memory: one RVE per worker (myoscale.rve.BYTES_PER_NODE x n^2 n_layers bytes each).
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from typing import Callable, Dict, Mapping, Optional

import numpy as np

from .. import _validate
from ..errors import InputError, SolverError
from ..runner import study

__all__ = ["two_step_case", "compression_case", "sweep", "ct_stiffness_study", "sigma_max_study",
           "ct_thickness_study", "ageing_study", "compression_study", "AGEING", "dask_available"]

#: Table 6-3: (σ_max, CT set, walls) of the three age groups.
AGEING = {"young": (30.0, "ct_soft", "thin"), "medium": (25.0, "ct_medium", "medium"),
          "old": (20.0, "ct_stiff", "thick")}

#: Defaults of a two-step case: SPEC.md §10 (λ 0.9..1.25 in steps of 0.01) on an 81 x 81 x 8 RVE.
TWO_STEP_DEFAULTS = {"n": 81, "n_layers": 8, "walls": "medium", "seed": 0, "ct": "ct_medium", "sigma_max": 30.0,
                     "stretch_min": 0.9, "stretch_max": 1.25, "stretch_step": 0.01, "activation_steps": 8,
                     "tol_R": 1e-8, "penalty_factor": 10.0}
COMPRESSION_DEFAULTS = {"n": 81, "n_layers": 8, "walls": "medium", "seed": 0, "ct": "ct_eq67", "case": 1,
                        "stretch_min": 0.85, "stretch_step": 0.01, "tol_R": 1e-8, "penalty_factor": 10.0}
#: The material whose small-strain Young's modulus sets the penalty of every case of a study (one β
#: for all the cases compared: the default β = 1e3 E_max / s would change with the CT law).
PENALTY_REFERENCE = {"two_step": "ct_stiff", "compression": "ct_eq67"}


def _penalty(kind: str, p: Mapping, n: int) -> float:
    """β = penalty_factor x 1e3 E_ref / s (SPEC.md §8 with E_ref of PENALTY_REFERENCE[kind]); the
    penalty error of the affine / end conditions is ~1/β (HOM-1: 1.4e-2 at factor 1 on 9^2 x 3)."""
    from ..mechanics import make_material

    m = make_material(PENALTY_REFERENCE[kind])
    mu, K = m.shear_modulus, m.bulk_modulus
    return _validate.positive("penalty_factor", p["penalty_factor"]) * 1e3 * 9.0 * K * mu / (3.0 * K + mu) * (n - 1)


def _params(defaults: Mapping, params: Mapping) -> dict:
    if not isinstance(params, Mapping):
        raise InputError(f"case parameters must be a mapping, got {type(params).__name__}")
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        raise InputError(f"unknown case parameter(s) {unknown}; known: {sorted(defaults)}")
    return {**defaults, **params}


def _ramp(first: float, last: float, step: float) -> np.ndarray:
    """first, first ± step, ..., last (last included; the count by myoscale's one rounding rule)."""
    n = _validate.step_count(abs(last - first), step, "stretch range")
    return first + np.sign(last - first) * step * np.arange(1, n + 1) if n else np.zeros(0)


def _box_where(centre, half):
    c, h = np.asarray(centre, dtype=float), np.asarray(half, dtype=float) * (1.0 + 1e-9)
    return lambda x: np.all(np.abs(np.asarray(x) - c) <= h, axis=1)


def two_step_case(params: Mapping) -> dict:
    """The two-step loading of one case (see the module docstring). Returns {"stretch": [...],
    "force": [...]} (λ ascending from stretch_min to stretch_max; force in N, the isometric value
    at λ = 1 included), "isometric_force", "ct_fraction", "n_nodes", "newton_iterations"."""
    from ..mechanics import NewtonOptions, fixed, prescribed
    from ..rve import CT, FIBRE, RVE

    p = _params(TWO_STEP_DEFAULTS, params)
    step = _validate.positive("stretch_step", p["stretch_step"])
    if not (0.0 < p["stretch_min"] <= 1.0 <= p["stretch_max"]):
        raise InputError(f"stretch_min <= 1 <= stretch_max is needed, got {p['stretch_min']}, {p['stretch_max']}")
    fibre = {"set": "blemker_muscle_table6_2", "sigma_max": float(p["sigma_max"])}
    from ..mechanics import make_material

    mats = {FIBRE: make_material(fibre.pop("set"), fibre), CT: p["ct"]}
    rve = RVE.honeycomb(int(p["n"]), int(p["n_layers"]), p["walls"], int(p["seed"]), ct=mats[CT],
                        fibre=mats[FIBRE], activation={FIBRE: 1.0}, threads=1, tol_R=float(p["tol_R"]),
                        penalty=_penalty("two_step", p, int(p["n"])))
    model = rve.model
    top, bottom = rve.plane(2, 1), rve.plane(2, 0)
    sp = np.asarray(rve.spacing)
    iters = 0
    o1 = NewtonOptions(load_steps=_validate.positive_int("activation_steps", p["activation_steps"]),
                       tol_R=float(p["tol_R"]), threads=1, store_states=False, penalty=rve.penalty)
    r1 = model.solve([fixed(top, "top"), fixed(bottom, "bottom")], options=o1)
    if not r1.converged:
        raise SolverError(f"two-step case {dict(params)}: step 1 (activation) failed: {r1.message}")
    iters += int(r1.step_iterations.sum())
    f_iso = float(r1.reactions["top"][-1, 2])
    corner, corner_x = np.zeros(3), np.array([1.0, 0.0, 0.0])
    o2 = NewtonOptions(load_steps=1, tol_R=float(p["tol_R"]), threads=1, store_states=False, penalty=rve.penalty)

    def stage2(lam: float, u0):
        conds = [prescribed(bottom, (0.0, 0.0, 0.0), "z", "bottom"), prescribed(top, (0.0, 0.0, lam - 1.0), "z", "top"),
                 prescribed(_box_where(corner, sp / 2), (0.0, 0.0, 0.0), "xy", "corner"),
                 prescribed(_box_where(corner_x, sp / 2), (0.0, 0.0, 0.0), "y", "corner_x")]
        r = model.solve(conds, options=o2, initial=u0)
        if not r.converged:
            raise SolverError(f"two-step case {dict(params)}: step 2 failed at stretch {lam:g}: {r.message}")
        return r

    branches = {}
    r = stage2(1.0, r1.u)  # release the in-plane constraint at λ = 1
    iters += int(r.step_iterations.sum())
    f1, u1 = float(r.reactions["top"][-1, 2]), r.u
    for name, last in (("concentric", p["stretch_min"]), ("eccentric", p["stretch_max"])):
        lams, forces, u = [], [], u1
        for lam in _ramp(1.0, last, step):
            r = stage2(float(lam), u)
            iters += int(r.step_iterations.sum())
            u = r.u
            lams.append(float(lam))
            forces.append(float(r.reactions["top"][-1, 2]))
        branches[name] = (lams, forces)
    conc, ecc = branches["concentric"], branches["eccentric"]
    return {"stretch": conc[0][::-1] + [1.0] + ecc[0], "force": conc[1][::-1] + [f1] + ecc[1],
            "isometric_force": f_iso, "ct_fraction": rve.ct_fraction, "n_nodes": int(rve.n_nodes),
            "newton_iterations": iters}


def compression_case(params: Mapping) -> dict:
    """One compression case of eq 6.11 (see the module docstring): {"stretch": [1, ...,
    stretch_min], "stress": [P̄33 (case 1) or P̄11 (case 2)], "ct_fraction", "n_nodes"}."""
    from ..rve import CT, FIBRE, RVE

    p = _params(COMPRESSION_DEFAULTS, params)
    case = p["case"]
    if case not in (1, 2):
        raise InputError(f"case must be 1 (along the fibre) or 2 (across), got {case!r}")
    if not 0.0 < p["stretch_min"] < 1.0:
        raise InputError(f"stretch_min must be in (0, 1), got {p['stretch_min']}")
    rve = RVE.honeycomb(int(p["n"]), int(p["n_layers"]), p["walls"], int(p["seed"]), ct=p["ct"],
                        fibre="muscle_matrix_sec6_3", threads=1, tol_R=float(p["tol_R"]),
                        penalty=_penalty("compression", p, int(p["n"])))
    lams = np.concatenate([[1.0], _ramp(1.0, p["stretch_min"], _validate.positive("stretch_step", p["stretch_step"]))])
    out, u = [], None
    for lam in lams:
        F0 = np.diag([1.0 / lam, 1.0, lam]) if case == 1 else np.diag([lam, 1.0, 1.0 / lam])
        r = rve.response(F0, tangent=False, initial=u)
        u = r.u
        out.append(float(r.P[2, 2] if case == 1 else r.P[0, 0]))
    return {"stretch": lams.tolist(), "stress": out, "ct_fraction": rve.ct_fraction, "n_nodes": int(rve.n_nodes)}


_CASE_FUNCTIONS = {"two_step": two_step_case, "compression": compression_case}


# ------------------------------------------------------------------------------------ sweeps
def dask_available() -> bool:
    """True when dask.distributed can be imported."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _case_file(folder: str, name: str) -> str:
    return os.path.join(folder, "cases", f"{name}.json")


def _load_done(folder: Optional[str], name: str, kind: str, params: dict):
    if folder is None:
        return None
    path = _case_file(folder, name)
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, ValueError):
        return None
    return d["result"] if d.get("kind") == kind and d.get("params") == params else None


def _save_done(folder: str, name: str, kind: str, params: dict, result: dict) -> None:
    path = _case_file(folder, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".json.part", dir=os.path.dirname(path))
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump({"kind": kind, "params": params, "result": result}, fh)
    os.replace(tmp, path)


def sweep(kind: str, cases: Mapping[str, Mapping], *, folder=None, scheduler: Optional[str] = None,
          workers: int = 2, report: Optional[Callable[[str], None]] = None) -> Dict[str, dict]:
    """Run the cases {name: parameters} of a case kind ("two_step" or "compression").

    scheduler: None (a dask.distributed LocalCluster of ``workers`` processes, one thread each),
    a scheduler address ("tcp://host:8786"), or "serial" (no Dask). Without Dask installed, None
    falls back to serial with a note through ``report``; an address then raises InputError.
    folder: where finished cases are kept (``cases/<name>.json``); cases already there with the
    same parameters are not run again. Returns {name: result} in the order of ``cases``."""
    if kind not in _CASE_FUNCTIONS:
        raise InputError(f"kind must be one of {sorted(_CASE_FUNCTIONS)}, got {kind!r}")
    if not isinstance(cases, Mapping) or not cases:
        raise InputError("cases must be a non-empty mapping name -> parameters")
    for name in cases:
        if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-." for c in name):
            raise InputError(f"case name {name!r} must be a non-empty string of letters, digits, '_', '-', '.'")
    if scheduler is not None and not isinstance(scheduler, str):
        raise InputError(f"scheduler must be None, 'serial' or an address string, got {scheduler!r}")
    workers = _validate.positive_int("workers", workers)
    report = report or (lambda message: None)
    fn = _CASE_FUNCTIONS[kind]
    params = {name: dict(p) for name, p in cases.items()}
    for name, p in params.items():
        _params(TWO_STEP_DEFAULTS if kind == "two_step" else COMPRESSION_DEFAULTS, p)  # refuse typos before work
    folder = None if folder is None else os.fspath(getattr(folder, "path", folder))
    results: Dict[str, dict] = {}
    for name, p in params.items():
        done = _load_done(folder, name, kind, p)
        if done is not None:
            results[name] = done
    todo = [name for name in params if name not in results]
    if results:
        report(f"sweep {kind}: {len(results)} of {len(params)} cases already done in {folder}; running {len(todo)}")

    def finish(name, result):
        results[name] = result
        if folder is not None:
            _save_done(folder, name, kind, params[name], result)
        report(f"sweep {kind}: case {name} done ({len(results)}/{len(params)})")

    if todo:
        use_dask = scheduler != "serial"
        if use_dask and not dask_available():
            if scheduler is not None:
                raise InputError(f"scheduler = {scheduler!r} needs dask.distributed (pip install "
                                 "'myoscale[dask]'), which is not installed")
            report("sweep: dask.distributed is not installed; running the cases serially "
                   "(pip install 'myoscale[dask]' for parallel sweeps)")
            use_dask = False
        if use_dask:
            _run_dask(fn, todo, params, scheduler, workers, finish)
        else:
            for name in todo:
                finish(name, fn(params[name]))
    return {name: results[name] for name in params}


def _run_dask(fn, todo, params, scheduler, workers, finish) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=min(workers, len(todo)), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = {client.submit(fn, params[name], key=f"myoscale-{name}-{time.monotonic_ns()}", pure=False): name
                   for name in todo}
        for fut in as_completed(futures):
            finish(futures[fut], fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ----------------------------------------------------------------------------------- studies
def _grid(base: Mapping, name: str, values: Mapping[str, Mapping]) -> Dict[str, dict]:
    return {f"{name}_{k}": {**base, **v} for k, v in values.items()}


def ct_stiffness_study(base: Optional[Mapping] = None, **sweep_kw) -> Dict[str, dict]:
    """CT soft / medium / stiff (Table 6-1), medium walls, σ_max 30: two-step force curves."""
    cases = _grid(base or {}, "ct", {k: {"ct": f"ct_{k}"} for k in ("soft", "medium", "stiff")})
    return sweep("two_step", cases, **sweep_kw)


def sigma_max_study(base: Optional[Mapping] = None, **sweep_kw) -> Dict[str, dict]:
    """σ_max 20 / 30 / 40 with medium CT: two-step force curves."""
    cases = _grid(base or {}, "sigma", {f"{s:g}": {"sigma_max": float(s)} for s in (20, 30, 40)})
    return sweep("two_step", cases, **sweep_kw)


def ct_thickness_study(base: Optional[Mapping] = None, **sweep_kw) -> Dict[str, dict]:
    """CT walls thin / medium / thick (§9.4) with medium CT: two-step force curves."""
    cases = _grid(base or {}, "walls", {k: {"walls": k} for k in ("thin", "medium", "thick")})
    return sweep("two_step", cases, **sweep_kw)


def ageing_study(base: Optional[Mapping] = None, **sweep_kw) -> Dict[str, dict]:
    """Table 6-3: young / medium / old (σ_max, CT, walls combined): two-step force curves."""
    cases = _grid(base or {}, "age", {k: {"sigma_max": s, "ct": ct, "walls": w} for k, (s, ct, w) in AGEING.items()})
    return sweep("two_step", cases, **sweep_kw)


def compression_study(base: Optional[Mapping] = None, **sweep_kw) -> Dict[str, dict]:
    """Eq 6.11: cases 1 and 2 with the eq 6.7 CT (original) and the asymmetric CT (modified)."""
    cases = {f"{law}_case{c}": {**(base or {}), "ct": ct, "case": c}
             for law, ct in (("original", "ct_eq67"), ("modified", "asymmetric_ct")) for c in (1, 2)}
    return sweep("compression", cases, **sweep_kw)


STUDIES = {"ct_stiffness": ct_stiffness_study, "sigma_max": sigma_max_study, "ct_thickness": ct_thickness_study,
           "ageing": ageing_study, "compression": compression_study}


# ------------------------------------------------------------------------------------ runner
def _check(values: dict, problems) -> None:
    r = values["rve"]
    if r["stretch_min"] >= 1.0:
        problems.append(f"rve.stretch_min = {r['stretch_min']:g} must be < 1")
    if r["study"] != "compression" and r["stretch_max"] <= 1.0:
        problems.append(f"rve.stretch_max = {r['stretch_max']:g} must be > 1")


@study("rve", sections=("rve", "sweep"), check=_check,
       doc="RVE studies of SPEC.md §10 (CT stiffness, sigma_max, CT thickness, ageing, compression) on Dask")
def run(config, folder, report) -> dict:
    """Run one study of STUDIES; writes cases/<name>.json per case (kept for re-runs), results.json
    with every case's curves, summary.json and (plots) figures."""
    t0 = time.perf_counter()
    r, s = config.values["rve"], config.values["sweep"]
    base = {"n": r["n"], "n_layers": r["n_layers"], "seed": r["seed"], "stretch_min": r["stretch_min"],
            "stretch_step": r["stretch_step"], "tol_R": r["tol_R"]}
    if r["study"] != "compression":
        base.update(stretch_max=r["stretch_max"], activation_steps=r["activation_steps"])
    scheduler = s["scheduler"] or ("serial" if s["workers"] == 0 else None)
    results = STUDIES[r["study"]](base, folder=folder.path, scheduler=scheduler, workers=max(1, s["workers"]),
                                  report=report)
    folder.write_json("results.json", results)
    summary = {"kind": "rve", "study": r["study"], "cases": sorted(results), "seconds": time.perf_counter() - t0}
    if r["plots"]:
        from ..plots import rve as plots

        summary["figures"] = plots.save_study_figures(folder, r["study"], results)
    folder.write_json("summary.json", summary)
    return summary
