"""The image-based continuum studies of SPEC.md §9.1-9.2 (the dissertation's chapter 7).

* :func:`tendon_stretch` -- IMG-1 (§7.2): a voxel cylinder of tendon (Table 3-2), the bottom
  slice fixed, the top slice moved axially (x, y held); the reaction force per load step.
  The suite compares it with a finite-element solution of the same voxels
  (tests/python/_skfem_reference.py); :func:`homogeneous_tendon_force` is the free-lateral
  uniaxial force (SPEC.md §6.4) printed for information.
* :func:`isometric_contraction` -- §9.1: a voxel model with both end slices fixed, the nodes
  next to bone on rollers (x, y held), the activation of the muscle nodes ramped from 0 to
  ``alpha``; the contractile force and the muscle-fibre stretch statistics per load step.
* :func:`aponeurosis_stiffness` -- IMG-3 (§7.4): the isometric study with the aponeurosis
  parameters C10, C20, C30, K scaled by s (fat always 0.1 x the unscaled ones).
* :func:`resolution_convergence` -- IMG-2 (§7.3): the isometric study on the label volume and
  on the same volume with every voxel split ``refine`` x ``refine`` in plane.

Each is also a study kind of ``myoscale run CONFIG.toml`` (``tendon_stretch``,
``isometric``, ``aponeurosis_stiffness``, ``resolution_convergence``; the configurations
are in examples/), writing into the results folder: the resolved ``config.toml`` (first),
CSV and JSON tables, VTK files (a ``.pvd`` series of every load step for the isometric
study, the final state otherwise), PNG figures (myoscale.plots.image_studies),
``summary.json`` and ``manifest.json`` (last).

Conventions. The contractile force is F = -(z reaction on the bottom slice) (N): the z-sum
of the penalty forces on the fixed bottom face (SPEC.md §9.1), positive when the muscle
pulls the ends together. The fibre stretch of a muscle node is lambda = |F~ N| (the full,
not the isochoric, stretch) at its SCNI cell; statistics over the muscle nodes: median,
mean, quartiles, standard deviation, min, max.

Memory: a model of N nodes costs the VoxelModel (~10 kB per node) plus the mechanics model
(~60 kB per node on 10^3-node models; the sparse factor grows faster than N in 3D) plus
24 N bytes per stored load step; the refined model of IMG-2 has refine^2 times the nodes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from .. import _validate as v
from ..errors import InputError, SolverError

__all__ = ["TendonResult", "IsometricResult", "StiffnessResult", "ConvergenceResult", "tendon_cylinder",
           "tendon_stretch", "homogeneous_tendon_force", "isometric_contraction", "aponeurosis_stiffness",
           "resolution_convergence", "refine_in_plane", "fibre_stretch_statistics", "scaled_material",
           "write_phantom_images", "STRETCH_STATISTICS", "SCALED_PARAMETERS"]

#: the statistics of the muscle-fibre stretch, in this order, in every table
STRETCH_STATISTICS = ("median", "mean", "q1", "q3", "std", "min", "max")
#: the CT parameters IMG-3 scales (SPEC.md §9.2)
SCALED_PARAMETERS = ("C10", "C20", "C30", "K")
#: memory estimate of a mechanics model per node (bytes), checked before any model is built
BYTES_PER_NODE = 70e3


# ------------------------------------------------------------------------------------ results
@dataclass
class TendonResult:
    """IMG-1: per load step the top displacement (cm), the axial reaction force (N) and the
    free-lateral homogeneous force (N, for information); the VoxelModel and SolveResult."""

    displacement: np.ndarray
    force: np.ndarray
    homogeneous: np.ndarray
    n_nodes: int
    area: float
    length: float
    model: object = field(repr=False)
    solve: object = field(repr=False)
    seconds: float = 0.0


@dataclass
class IsometricResult:
    """§9.1 isometric contraction: per load step the activation (alpha x load), the
    contractile force F (N) and the fibre-stretch statistics (name -> (S,) arrays,
    :data:`STRETCH_STATISTICS`); the reactions of every condition (name -> (S, 3) N); the
    VoxelModel, the MechanicsModel and the SolveResult; timings (s)."""

    activation: np.ndarray
    force: np.ndarray
    stretch: Dict[str, np.ndarray]
    reactions: Dict[str, np.ndarray]
    n_nodes: int
    model: object = field(repr=False)
    mechanics: object = field(repr=False)
    solve: object = field(repr=False)
    seconds: Dict[str, float] = field(default_factory=dict)

    def fibre_stretch(self, state: int = -1) -> np.ndarray:
        """lambda = |F~ N| at every node of a stored load step (0 where there is no fibre)."""
        return _node_stretch(self.solve.deformation_gradients(state), self.model)


@dataclass
class StiffnessResult:
    """IMG-3: one IsometricResult per scale s; the checks of SPEC.md §9.2 / issue 18:
    ``increasing`` (F at full activation strictly increasing in s), ``saturation`` =
    |F(s_4) - F(s_3)| / |F(s_3) - F(s_2)| (<= 0.25 asserted), ``median_increasing``."""

    scales: np.ndarray
    cases: Tuple[IsometricResult, ...] = field(repr=False)

    @property
    def final_force(self) -> np.ndarray:
        return np.array([c.force[-1] for c in self.cases])

    @property
    def final_median_stretch(self) -> np.ndarray:
        return np.array([c.stretch["median"][-1] for c in self.cases])

    @property
    def increasing(self) -> bool:
        return bool(np.all(np.diff(self.final_force) > 0))

    @property
    def saturation(self) -> float:
        f = self.final_force
        if f.size < 3:
            return float("nan")
        return float(abs(f[-1] - f[-2]) / abs(f[-2] - f[-3])) if f[-2] != f[-3] else float("inf")

    @property
    def median_increasing(self) -> bool:
        return bool(np.all(np.diff(self.final_median_stretch) > 0))


@dataclass
class ConvergenceResult:
    """IMG-2: the coarse and the in-plane refined IsometricResult; ``change`` (S,) =
    |F_fine - F_coarse| / |F_fine| per load step and its maximum ``max_change``."""

    refine: int
    coarse: IsometricResult = field(repr=False)
    fine: IsometricResult = field(repr=False)

    @property
    def change(self) -> np.ndarray:
        return np.abs(self.fine.force - self.coarse.force) / np.abs(self.fine.force)

    @property
    def max_change(self) -> float:
        return float(self.change.max())


# ---------------------------------------------------------------------------------- geometry
def tendon_cylinder(radius: float = 0.5, length: float = 19.0, spacing=(0.1, 0.1, 0.5)) -> np.ndarray:
    """The IMG-1 voxel cylinder (SPEC.md §9.2): a (n + 2, n + 2, n_z) bool mask, True where the
    voxel centre lies within ``radius`` (cm) of the axis; n = round(2 radius / s_x) voxels across
    (s_x = s_y required), n_z = round(length / s_z), with one background voxel around the section,
    as in an image: SCNI clips the cells at the image's bounding box (SPEC.md §7.3), so without
    the margin the outermost voxels would be half cells and the section too small by half a voxel
    on each side (the RK force came out 35 % below FE on 4 x 4 voxels per section). Memory: 1 byte
    per voxel."""
    r = v.positive("radius", radius)
    ell = v.positive("length", length)
    sp = _spacing(spacing)
    if sp[0] != sp[1]:
        raise InputError(f"spacing: the cylinder needs s_x = s_y (a round section), got {sp.tolist()}")
    n = v.step_count(2.0 * r, sp[0], "radius")
    nz = v.step_count(ell, sp[2], "length")
    if n < 2 or nz < 2:
        raise InputError(f"radius = {r:g} cm, length = {ell:g} cm with spacing {sp.tolist()} cm give {n} x {n} x "
                         f"{nz} voxels: at least 2 per direction are needed")
    v.memory(f"tendon cylinder of {n + 2} x {n + 2} x {nz} voxels", float(n + 2) * (n + 2) * nz)
    c = (np.arange(n) + 0.5) * sp[0] - 0.5 * n * sp[0]
    disk = np.pad(c[:, None] ** 2 + c[None, :] ** 2 <= r * r, 1)
    return np.repeat(disk[:, :, None], nz, axis=2)


def refine_in_plane(volume, factor: int = 2) -> np.ndarray:
    """The volume with every voxel split factor x factor in the (x, y) plane (labels, or
    fibres of shape (nx, ny, nz, 3)): the same geometry on a finer in-plane grid (IMG-2)."""
    k = v.positive_int("factor", factor, minimum=1)
    a = np.asarray(volume)
    if a.ndim not in (3, 4) or (a.ndim == 4 and a.shape[3] != 3):
        raise InputError(f"volume must be (nx, ny, nz) or (nx, ny, nz, 3), got shape {a.shape}")
    v.memory(f"in-plane refinement x {k} of {a.shape}", float(a.nbytes) * k * k)
    return np.repeat(np.repeat(a, k, axis=0), k, axis=1)


def write_phantom_images(folder, shape=(16, 12, 12), spacing=(0.625, 2.0 / 3.0, 2.0), seed: int = 0,
                         labels_name: str = "ta_labels.nii.gz", dti_name: str = "ta_dti.nii.gz") -> Tuple[str, str]:
    """Write the calf phantom (myoscale.imaging.phantoms.calf_phantom) as the image data a user
    brings: a NIfTI label volume and a NIfTI DTI tensor volume (6 components per voxel in the
    NIfTI order xx, xy, yy, xz, yz, zz; D = 1e-3 (0.5 I + 1.5 f f^T) mm^2/s at muscle voxels,
    0.5e-3 I elsewhere), both with mm units in the header. Returns the two paths. Memory:
    ~100 bytes per voxel."""
    import os

    import nibabel as nib

    from ..imaging import phantoms

    if not isinstance(folder, (str, os.PathLike)) or not os.path.isdir(folder):
        raise InputError(f"folder must be an existing folder, got {folder!r}")
    for nm, val in (("labels_name", labels_name), ("dti_name", dti_name)):
        if not isinstance(val, str) or not val.endswith((".nii", ".nii.gz")) or os.sep in val:
            raise InputError(f"{nm} must be a file name ending in .nii or .nii.gz, got {val!r}")
    sp = _spacing(spacing)
    vol, fib, _ = phantoms.calf_phantom(shape=shape, spacing=tuple(sp), seed=seed)
    v.memory(f"phantom images of {vol.data.size} voxels", 100.0 * vol.data.size)
    affine = np.diag(list(10.0 * sp) + [1.0])  # mm
    D = 0.5e-3 * np.eye(3) + 1.5e-3 * np.einsum("...i,...j->...ij", fib, fib)
    six = np.stack([D[..., 0, 0], D[..., 0, 1], D[..., 1, 1], D[..., 0, 2], D[..., 1, 2], D[..., 2, 2]], axis=-1)
    paths = []
    for name, data in ((labels_name, vol.data.astype(np.int16)), (dti_name, six.astype(np.float32))):
        img = nib.Nifti1Image(data, affine)
        img.header.set_xyzt_units("mm")
        path = os.path.join(os.fspath(folder), name)
        nib.save(img, path)
        paths.append(path)
    return paths[0], paths[1]


def _spacing(spacing) -> np.ndarray:
    sp = np.atleast_1d(v.array("spacing", spacing))
    if sp.ndim != 1 or sp.size not in (1, 3):
        raise InputError(f"spacing must be one number or 3 numbers (cm), got {spacing!r}")
    sp = np.repeat(sp, 3) if sp.size == 1 else sp
    if np.any(sp <= 0):
        raise InputError(f"spacing must be > 0 cm, got {sp.tolist()}")
    return sp


# --------------------------------------------------------------------------------- materials
def scaled_material(material, factor: float, names: Sequence[str] = SCALED_PARAMETERS):
    """The material (a Material or a named set) with the parameters ``names`` multiplied by
    ``factor`` (> 0): IMG-3's CT scaling C10, C20, C30, K -> s C10, ..."""
    from ..mechanics import Material, make_material

    s = v.positive("factor", factor)
    m = material if isinstance(material, Material) else make_material(material)
    missing = [nm for nm in names if nm not in m.parameters]
    if missing:
        raise InputError(f"material: {m.name!r} ({m.law}) has no parameter(s) {missing} to scale; IMG-3 scales "
                         f"{', '.join(names)} of a reduced-polynomial CT set (e.g. 'ct_medium')")
    return make_material(m.law, {k: (s * val if k in names else val) for k, val in m.parameters.items()})


def homogeneous_tendon_force(material, stretch, area: float) -> np.ndarray:
    """The axial force (N) of a bar of cross-section ``area`` (cm^2) under free-lateral
    uniaxial stretch lambda (SPEC.md §6.4; F = diag(l, l, lambda), P_xx = 0): P_zz x area."""
    from scipy.optimize import brentq

    from ..mechanics import Material, make_material

    m = material if isinstance(material, Material) else make_material(material)
    lam = np.atleast_1d(v.array("stretch", stretch))
    if np.any(lam <= 0):
        raise InputError(f"stretch must be > 0 (stretch ratios), got {lam.min():g}")
    a = v.positive("area", area)
    out = np.empty(lam.size)
    for k, L in enumerate(lam.ravel()):  # one scalar root per stretch (a handful of load steps)
        def pxx(l):
            return m.stress(np.diag([l, l, L]))[0, 0]
        lat = 1.0 if L == 1.0 else brentq(pxx, 0.2 / np.sqrt(L), 1.5, xtol=1e-14)
        out[k] = m.stress(np.diag([lat, lat, L]))[2, 2] * a
    return out.reshape(lam.shape)


# ------------------------------------------------------------------------------- statistics
def fibre_stretch_statistics(F, fibres) -> Dict[str, float]:
    """Median, mean, quartiles, standard deviation, min and max of lambda = |F N| over the
    points with a fibre (F (n, 3, 3), fibres (n, 3); rows with a zero fibre are skipped)."""
    Fa = v.array("F", F, shape=(None, 3, 3))
    N = v.array("fibres", fibres, shape=(Fa.shape[0], 3))
    has = np.any(N != 0, axis=1)
    if not has.any():
        raise InputError("fibres: no point has a fibre direction (no muscle node)")
    lam = np.linalg.norm(np.einsum("nij,nj->ni", Fa[has], N[has]), axis=1)
    q1, med, q3 = np.percentile(lam, [25.0, 50.0, 75.0])
    return {"median": float(med), "mean": float(lam.mean()), "q1": float(q1), "q3": float(q3),
            "std": float(lam.std()), "min": float(lam.min()), "max": float(lam.max())}


def _node_stretch(F_cells: np.ndarray, model) -> np.ndarray:
    N = np.asarray(model.fibres)
    cell_node = model.cells.cell_node
    lam = np.linalg.norm(np.einsum("nij,nj->ni", F_cells, N[cell_node]), axis=1)
    out = np.zeros(model.n_nodes)
    out[cell_node] = lam  # voxel cells: one cell per node
    return np.where(np.any(N != 0, axis=1), out, 0.0)


# ------------------------------------------------------------------------------ the studies
def _options(options, threads):
    from ..mechanics import NewtonOptions

    if options is None:
        return NewtonOptions(load_steps=8, threads=threads)
    if not isinstance(options, NewtonOptions):
        raise InputError(f"options must be a myoscale.mechanics.NewtonOptions, got {type(options).__name__}")
    return options


def _check_solve(res, what: str):
    if not res.converged:
        raise SolverError(f"{what}: Newton failed at load {res.load:g} ({res.message}) after "
                          f"{res.step_loads.size} converged load steps")


def tendon_stretch(radius: float = 0.5, length: float = 19.0, spacing=(0.1, 0.1, 0.5), stretch: float = 2.0,
                   material="tendon", options=None, threads: Optional[int] = None) -> TendonResult:
    """IMG-1 (SPEC.md §9.2): the tendon cylinder (:func:`tendon_cylinder`), its bottom slice
    fixed, its top slice moved by ``stretch`` (cm) along z in ``options.load_steps`` steps
    (x, y held there): the reaction force on the top slice per step. The boundary nodes are
    the voxel centres of the end slices, so the stretched length is length - s_z.

    options: a myoscale.mechanics.NewtonOptions (default 10 load steps). Raises SolverError
    if Newton fails. Memory: see the module docstring (the §9.2 size has ~3000 nodes)."""
    from ..mechanics import NewtonOptions, fixed, prescribed
    from ..model import VoxelModel

    t0 = time.perf_counter()
    d = v.positive("stretch", stretch)
    v.threads("threads", threads)
    opts = NewtonOptions(load_steps=10, threads=threads) if options is None else _options(options, threads)
    mask = tendon_cylinder(radius, length, spacing)
    sp = _spacing(spacing)
    n = int(mask.sum())
    v.memory(f"a mechanics model of {n} nodes (the tendon cylinder)", BYTES_PER_NODE * n)
    vm = VoxelModel(mask.astype(np.int8), sp, {1: "tendon"}, threads=threads)
    mech = vm.mechanics({1: material}, threads=threads)
    conds = [fixed(vm.where("bottom"), "bottom"), prescribed(vm.where("top"), (0.0, 0.0, d), "xyz", "top")]
    res = mech.solve(conds, options=opts)
    _check_solve(res, "tendon_stretch")
    area = float(mask[:, :, 0].sum() * sp[0] * sp[1])
    ell = float((mask.shape[2] - 1) * sp[2])
    disp = res.step_loads * d
    return TendonResult(disp, res.reactions["top"][:, 2].copy(),
                        homogeneous_tendon_force(mech.materials[1], 1.0 + disp / ell, area), vm.n_nodes, area, ell,
                        vm, res, time.perf_counter() - t0)


def _label_of(model, tissue: str) -> np.ndarray:
    return np.unique(model.labels[model.tissue == tissue])


def isometric_contraction(model, materials: Mapping, alpha: float = 0.95, activated: Sequence[str] = ("muscle",),
                          rollers: bool = True, options=None, threads: Optional[int] = None) -> IsometricResult:
    """SPEC.md §9.1 isometric contraction of a :class:`myoscale.model.VoxelModel`.

    materials: label -> material (a Material or a named set) for every label of the model.
    The top and bottom slices are fixed, the nodes next to bone held in x and y (``rollers``;
    a model without bone contact is refused), and the activation of the nodes of the
    ``activated`` tissues ramps from 0 to ``alpha`` over options.load_steps (default 8).
    Refused before any solve: a model without muscle nodes, alpha not in (0, 1], rollers
    without bone contact. Raises SolverError if Newton fails."""
    from ..model import VoxelModel

    t0 = time.perf_counter()
    if not isinstance(model, VoxelModel):
        raise InputError(f"model must be a myoscale.model.VoxelModel, got {type(model).__name__}")
    a_end = v.finite("alpha", alpha)
    if not 0.0 < a_end <= 1.0:
        raise InputError(f"alpha = {a_end:g} must be in (0, 1] (the activation at full load)")
    rollers = v.flag("rollers", rollers)
    v.threads("threads", threads)
    opts = _options(options, threads)
    if isinstance(activated, str) or not all(isinstance(t, str) for t in activated):
        raise InputError(f"activated must be a list of tissue names, got {activated!r}")
    if not isinstance(materials, Mapping):
        raise InputError(f"materials must be a mapping label -> material, got {type(materials).__name__}")
    if not np.any(model.tissue == "muscle"):
        raise InputError(f"model: no muscle voxel among the nodes (tissues {sorted(set(model.tissue.tolist()))}): "
                         "the isometric study needs muscle")
    act_nodes = np.isin(model.tissue, list(activated))
    if not act_nodes.any():
        raise InputError(f"activated = {list(activated)}: the model has no node of these tissues")
    if rollers and model.boundary_sets.get("bone", np.zeros(0)).size == 0:
        raise InputError("rollers: the model has no node next to a bone voxel (empty 'bone' set); give a label "
                         "volume with bone, or rollers = False")
    missing = sorted(set(np.unique(model.labels).tolist()) - {int(k) for k in materials})
    if missing:
        raise InputError(f"materials: no material for label(s) {missing}")
    v.memory(f"a mechanics model of {model.n_nodes} nodes", BYTES_PER_NODE * model.n_nodes)
    activation = np.where(act_nodes, a_end, 0.0)
    mech = model.mechanics(dict(materials), activation=activation, threads=threads)
    conds = model.spec_conditions()
    if not rollers:
        conds = [c for c in conds if c.name != "bone"]
    t1 = time.perf_counter()
    res = mech.solve(conds, options=opts)
    _check_solve(res, "isometric_contraction")
    t2 = time.perf_counter()
    stats = {k: np.empty(res.step_loads.size) for k in STRETCH_STATISTICS}
    muscle = model.tissue == "muscle"
    fib = np.where(muscle[:, None], model.fibres, 0.0)
    for k in range(res.step_loads.size):
        st = fibre_stretch_statistics(res.deformation_gradients(k), fib[model.cells.cell_node])
        for name in STRETCH_STATISTICS:
            stats[name][k] = st[name]
    return IsometricResult(a_end * res.step_loads, -res.reactions["bottom"][:, 2], stats,
                           {k: r.copy() for k, r in res.reactions.items()}, model.n_nodes, model, mech, res,
                           {"build": t1 - t0, "solve": t2 - t1, "statistics": time.perf_counter() - t2,
                            "total": time.perf_counter() - t0,
                            "per_load_step": (t2 - t1) / max(res.step_loads.size, 1)})


def aponeurosis_stiffness(model, materials: Mapping, scales: Sequence[float] = (0.1, 1.0, 10.0, 100.0),
                          tissue: str = "aponeurosis", fat_factor: float = 0.1, alpha: float = 0.95,
                          rollers: bool = True, options=None, threads: Optional[int] = None,
                          progress=None) -> StiffnessResult:
    """IMG-3 (SPEC.md §9.2): :func:`isometric_contraction` once per scale s, with the labels of
    ``tissue`` given their material scaled by s (:func:`scaled_material`: C10, C20, C30, K)
    and the fat labels ``fat_factor`` x the unscaled one (independent of s). scales: at least
    2 values > 0, increasing. progress(done, total) after each case (returning False stops:
    the result holds the cases done)."""
    sc = v.array("scales", scales, ndim=1)
    if sc.size < 2 or np.any(sc <= 0) or np.any(np.diff(sc) <= 0):
        raise InputError(f"scales must be at least 2 increasing stiffness scales > 0, got {sc.tolist()}")
    v.positive("fat_factor", fat_factor)
    if not isinstance(materials, Mapping):
        raise InputError(f"materials must be a mapping label -> material, got {type(materials).__name__}")
    labels = _label_of(model, tissue) if hasattr(model, "tissue") else np.zeros(0)
    if labels.size == 0:
        raise InputError(f"tissue = {tissue!r}: the model has no {tissue} node to scale")
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be a callable (done, total) -> bool or None, got {progress!r}")
    base = {int(lb): materials[int(lb)] for lb in labels if int(lb) in materials}
    fat = {int(lb) for lb in _label_of(model, "fat")}
    if not base:
        raise InputError(f"materials: no material for the {tissue} label(s) {labels.tolist()}")
    ref = next(iter(base.values()))
    fat_mat = scaled_material(ref, fat_factor) if fat else None
    cases = []
    for k, s in enumerate(sc):
        mats = dict(materials)
        mats.update({lb: scaled_material(m, float(s)) for lb, m in base.items()})
        mats.update({lb: fat_mat for lb in fat})
        cases.append(isometric_contraction(model, mats, alpha, rollers=rollers, options=options, threads=threads))
        if progress is not None and progress(k + 1, sc.size) is False:
            break
    return StiffnessResult(sc[:len(cases)], tuple(cases))


def resolution_convergence(labels, spacing, tissues: Mapping, materials: Mapping, fibres=None, refine: int = 2,
                           alpha: float = 0.95, rollers: bool = True, options=None,
                           threads: Optional[int] = None) -> ConvergenceResult:
    """IMG-2 (SPEC.md §9.2): :func:`isometric_contraction` of the label volume (labels (nx, ny,
    nz), spacing (3,) cm, tissues label -> tissue, fibres (nx, ny, nz, 3) or None) and of the
    same volume with every voxel split refine x refine in plane (:func:`refine_in_plane`;
    spacing s_x / refine, s_y / refine, s_z): the same muscle at two in-plane resolutions."""
    from ..model import VoxelModel

    k = v.positive_int("refine", refine, minimum=2)
    sp = _spacing(spacing)
    lab = np.asarray(labels)
    fine_nodes = float(np.isin(lab, [lb for lb, t in dict(tissues).items() if t not in ("bone", "background")]).sum()
                       ) * k * k if isinstance(tissues, Mapping) else 0.0
    v.memory(f"the refined model of {int(fine_nodes)} nodes", BYTES_PER_NODE * fine_nodes)
    coarse_model = VoxelModel(lab, sp, tissues, fibres, threads=threads)
    res_c = isometric_contraction(coarse_model, materials, alpha, rollers=rollers, options=options, threads=threads)
    fine_model = VoxelModel(refine_in_plane(lab, k), sp / np.array([k, k, 1.0]), tissues,
                            None if fibres is None else refine_in_plane(fibres, k), threads=threads)
    res_f = isometric_contraction(fine_model, materials, alpha, rollers=rollers, options=options, threads=threads)
    return ConvergenceResult(k, res_c, res_f)


# ------------------------------------------------------------------------- the study kinds
# (myoscale run CONFIG.toml; registered with myoscale.runner, configured by myoscale.config.SECTIONS)
from ..runner import study  # noqa: E402  (the registry imports this module lazily)
from .voxel_mechanics import _check_fibres, _material, _suggest, newton_options, volume_inputs  # noqa: E402

_SECTIONS = ("model", "tissues", "materials", "activation", "isometric", "solver")


def _model_problems(values: dict, problems) -> None:
    """Cross-key checks shared by the isometric kinds (before any work)."""
    from ..config import NON_NODE_TISSUES

    model, materials = values["model"], values["materials"]
    if model["source"] == "box":
        problems.append("model.source = 'box': the image studies need a label volume (source = 'phantom' or "
                        "'image'); a box of muscle is the voxel_mechanics study")
        return
    tissues = {int(k): t for k, t in values["tissues"].items()}
    if model["source"] == "phantom":
        from ..imaging.phantoms import PHANTOM_LABELS

        tissues = {**PHANTOM_LABELS, **tissues}
        if values["isometric"]["rollers"] and "bone" not in tissues.values():
            problems.append("isometric.rollers = true, but [tissues] maps no label to 'bone': the boundary set "
                            "'bone' (the rollers) would be empty; set isometric.rollers = false")
    elif not tissues:
        problems.append("[tissues] is required with model.source = 'image': \"<label>\" = \"<tissue>\" for every "
                        "label of the volume")
        return
    if "muscle" not in tissues.values():
        problems.append(f"[tissues] maps no label to 'muscle' ({tissues}): the study selects no muscle voxels")
    node_tissues = {t for t in tissues.values() if t not in NON_NODE_TISSUES}
    for t in sorted(node_tissues - set(materials)):
        problems.append(f"materials.{t} is missing: the model has {t} nodes (e.g. {t} = \"{_suggest(t)}\")")
    if model["source"] == "image":
        _check_fibres(model, materials, node_tissues & set(materials), problems)
    act = values["activation"]
    if not act["alpha"] > 0:
        problems.append("activation.alpha must be > 0 (the activation at full load; SPEC.md §9.1: 1.0 in §7.1, "
                        "0.95 in §7.3-7.4)")
    for t in act["tissues"]:
        if t not in node_tissues:
            problems.append(f"activation.tissues: the model has no {t!r} nodes ({', '.join(sorted(node_tissues))})")
        elif t in materials and not _material(materials[t]).uses_activation:
            problems.append(f"activation.tissues: the {t} material {materials[t]['set']!r} has no activation term")


def _check_stiffness(values: dict, problems) -> None:
    _model_problems(values, problems)
    st, materials = values["stiffness"], values["materials"]
    if st["phantom_distal"] != "fat" and values["model"]["source"] != "phantom":
        problems.append(f"stiffness.phantom_distal = {st['phantom_distal']!r} needs model.source = 'phantom' (it "
                        "is an option of the synthetic phantom)")
    sc = st["scales"]
    if any(b <= a for a, b in zip(sc, sc[1:])):
        problems.append(f"stiffness.scales = {sc} must increase")
    t = st["tissue"]
    if t in materials:
        missing = [p for p in SCALED_PARAMETERS if p not in materials[t]]
        if missing:
            problems.append(f"materials.{t} = {materials[t]['set']!r} has no {', '.join(missing)}: IMG-3 scales "
                            f"{', '.join(SCALED_PARAMETERS)} of a reduced-polynomial set (e.g. 'ct_medium')")


def _build(values: dict, report, refine: int = 1, distal: str = "fat"):
    """(VoxelModel, {label: material}) of a resolved config; InputError before any solve.
    distal: calf_phantom's option for a phantom model (IMG-3's stiffness.phantom_distal)."""
    from ..model import VoxelModel

    labels, spacing, fibres, tissues, node_tissues = volume_inputs(values)
    if distal != "fat" and values["model"]["source"] == "phantom":
        from ..imaging import phantoms

        vol, fibres, _ = phantoms.calf_phantom(labels.shape, tuple(spacing), values["model"]["seed"], distal=distal)
        labels = vol.data
    if "muscle" not in node_tissues.values() or not np.isin(
            labels, [lb for lb, t in node_tissues.items() if t == "muscle"]).any():
        raise InputError(f"[tissues]: no voxel of the label volume is muscle (labels {sorted(node_tissues)} -> "
                         f"{sorted(set(node_tissues.values()))}): the study selects no muscle voxels")
    keep = {lb: t for lb, t in tissues.items() if t != "background"}
    if refine > 1:
        labels = refine_in_plane(labels, refine)
        fibres = None if fibres is None else refine_in_plane(fibres, refine)
        spacing = spacing / np.array([refine, refine, 1.0])
    n = int(np.isin(labels, list(node_tissues)).sum())
    v.memory(f"a mechanics model of {n} nodes (the node voxels of {labels.shape})", BYTES_PER_NODE * n)
    report(f"voxel model: {labels.shape} voxels ({n} nodes), spacing {spacing.tolist()} cm")
    vm = VoxelModel(labels, spacing, keep, fibres, threads=values["solver"]["threads"] or None)
    if values["isometric"]["rollers"] and vm.boundary_sets.get("bone", np.zeros(0)).size == 0:
        raise InputError("isometric.rollers = true, but no node lies next to a bone voxel: the boundary set "
                         "'bone' (the rollers) is empty; set isometric.rollers = false or give a volume with bone")
    mats = {lb: _material(values["materials"][t]) for lb, t in node_tissues.items()}
    return vm, mats


def _progress(report, what: str):
    def progress(done, total):
        report(f"  {what}: load step {done}/{total}")
        return True
    return progress


def _isometric_run(values, report, model, mats, what: str):
    act = values["activation"]
    return isometric_contraction(model, mats, act["alpha"], activated=act["tissues"],
                                 rollers=values["isometric"]["rollers"],
                                 options=newton_options(values["solver"], _progress(report, what)),
                                 threads=values["solver"]["threads"] or None)


def _static_fields(res: IsometricResult) -> dict:
    from ..config import TISSUES

    vm = res.model
    return {"labels": vm.labels, "tissue": np.array([TISSUES.index(t) for t in vm.tissue], dtype=np.int64),
            "fibres": vm.fibres}


def _final_vtk(folder, res: IsometricResult, name: str) -> None:
    from ..vtk import write_voxels

    vm, sol = res.model, res.solve
    psi = res.mechanics.rk.shape_functions(vm.nodes, gradients=False).psi
    sigma = sol.nodal_stress()  # smoothed, with the wall tractions (issue 16)
    write_voxels(folder, (vm.nodes, np.asarray(vm.spacing)),
                 {"displacement": psi @ sol.u, "cauchy_stress": sigma, "fibre_stretch": res.fibre_stretch(),
                  "activation": res.activation[-1] * (res.mechanics.activation > 0), **_static_fields(res)}, name=name)


def _curve_table(res: IsometricResult):
    S = res.force.size
    names = list(res.reactions)
    header = (["step", "activation", "force_N"] + [f"stretch_{k}" for k in STRETCH_STATISTICS]
              + [f"{nm}_F{c}" for nm in names for c in "xyz"])
    table = np.column_stack([np.arange(1, S + 1), res.activation, res.force]
                            + [res.stretch[k] for k in STRETCH_STATISTICS] + [res.reactions[nm] for nm in names])
    return header, table


def _curve_json(res: IsometricResult) -> dict:
    return {"activation": res.activation.tolist(), "force_N": res.force.tolist(),
            "fibre_stretch": {k: res.stretch[k].tolist() for k in STRETCH_STATISTICS},
            "reactions_N": {k: r.tolist() for k, r in res.reactions.items()},
            "newton_iterations": res.solve.step_iterations.tolist(), "n_nodes": int(res.n_nodes),
            "newton": _newton_counts(res.solve), "seconds": res.seconds}


def _newton_counts(sol) -> dict:
    """How Newton solved (the method "auto" picked, factorizations, GMRES iterations, the
    Krylov -> direct rule's exact-tangent steps): what the run time of a study depends on."""
    return {"method": sol.method, "linear_backend": sol.linear_backend, "cutbacks": int(sol.cutbacks),
            "refactorizations": int(sol.refactorizations), "krylov_iterations": int(sol.krylov_iterations),
            "fallback_steps": int(sol.fallback_steps), "direct_fallbacks": int(sol.direct_fallbacks)}


def _final_stats(res: IsometricResult) -> dict:
    return {k: float(res.stretch[k][-1]) for k in STRETCH_STATISTICS}


@study("isometric", sections=_SECTIONS, check=_model_problems,
       doc="SPEC.md §9.1 isometric contraction of a phantom / image model: force and fibre stretch vs activation")
def run_isometric(config, folder, report) -> dict:
    from ..plots import image_studies as plots
    from ..vtk import PvdSeries, write_voxels

    t0 = time.perf_counter()
    values = config.values
    vm, mats = _build(values, report)
    res = _isometric_run(values, report, vm, mats, "isometric")
    header, table = _curve_table(res)
    folder.write_csv("force.csv", header, table)
    folder.write_json("force.json", {"units": {"force": "N", "activation": "1", "stretch": "1"}, **_curve_json(res)})
    psi = res.mechanics.rk.shape_functions(vm.nodes, gradients=False).psi
    geometry = (vm.nodes, np.asarray(vm.spacing))
    active = res.mechanics.activation > 0
    with PvdSeries(folder, "state") as series:
        for k in range(res.force.size):
            name = series.next_name()
            write_voxels(folder, geometry, {"displacement": psi @ res.solve.states[k],
                                            "fibre_stretch": res.fibre_stretch(k),
                                            "activation": res.activation[k] * active, **_static_fields(res)},
                         name=name)
            series.add(float(res.activation[k]), name)
    _final_vtk(folder, res, "final.vtu")
    name = values["study"].get("name") or "isometric contraction"
    folder.write_figure("force_activation.png", plots.force_activation_figure(
        {name: (res.activation, res.force)}, title="SPEC.md §9.1 isometric contraction"))
    folder.write_figure("fibre_stretch.png", plots.fibre_stretch_figure(
        {f"α = {a:.3g}": {k: res.stretch[k][i] for k in STRETCH_STATISTICS} for i, a in enumerate(res.activation)},
        title="muscle-fibre stretch per load step"))
    summary = {"kind": "isometric", "name": values["study"].get("name"), "n_nodes": int(vm.n_nodes),
               "alpha": float(res.activation[-1]), "force_at_full_activation_N": float(res.force[-1]),
               "fibre_stretch_at_full_activation": _final_stats(res), "load_steps": int(res.force.size),
               "seconds": {**res.seconds, "study_total": time.perf_counter() - t0}}
    folder.write_json("summary.json", summary)
    report(f"isometric: F = {res.force[-1]:.4g} N at alpha = {res.activation[-1]:g} ({vm.n_nodes} nodes, "
           f"{time.perf_counter() - t0:.1f} s)")
    return summary


@study("aponeurosis_stiffness", sections=_SECTIONS + ("stiffness",), check=_check_stiffness,
       doc="IMG-3 (SPEC.md §9.2): isometric force and fibre stretch for aponeurosis stiffness scales s")
def run_aponeurosis_stiffness(config, folder, report) -> dict:
    from ..plots import image_studies as plots

    t0 = time.perf_counter()
    values = config.values
    st = values["stiffness"]
    vm, mats = _build(values, report, distal=st["phantom_distal"])
    act = values["activation"]

    def progress(done, total):
        report(f"aponeurosis_stiffness: case {done}/{total} done")
        return True

    res = aponeurosis_stiffness(vm, mats, st["scales"], tissue=st["tissue"], fat_factor=st["fat_factor"],
                                alpha=act["alpha"], rollers=values["isometric"]["rollers"],
                                options=newton_options(values["solver"]), threads=values["solver"]["threads"] or None,
                                progress=progress)
    rows, curves = [], {}
    for s, case in zip(res.scales, res.cases):
        header, table = _curve_table(case)
        rows.append(np.column_stack([np.full(table.shape[0], s), table]))
        curves[f"s = {s:g}"] = case
        _final_vtk(folder, case, f"final_s{s:g}.vtu")
    folder.write_csv("curves.csv", ["scale"] + header, np.vstack(rows))
    final = np.column_stack([res.scales, res.final_force] + [[c.stretch[k][-1] for c in res.cases]
                                                             for k in STRETCH_STATISTICS])
    folder.write_csv("stiffness.csv", ["scale", "force_N"] + [f"stretch_{k}" for k in STRETCH_STATISTICS], final)
    checks = {"force_increasing": res.increasing, "saturation_ratio": res.saturation,
              "saturating": bool(res.saturation <= 0.25), "median_stretch_increasing": res.median_increasing}
    folder.write_json("stiffness.json", {"scales": res.scales.tolist(), "tissue": st["tissue"],
                                         "fat_factor": st["fat_factor"], "phantom_distal": st["phantom_distal"],
                                         "final_force_N": res.final_force.tolist(),
                                         "checks": checks,
                                         "cases": {k: _curve_json(c) for k, c in curves.items()}})
    folder.write_figure("force_activation.png", plots.force_activation_figure(
        {k: (c.activation, c.force) for k, c in curves.items()}, title="IMG-3: aponeurosis stiffness scale s"))
    folder.write_figure("fibre_stretch.png", plots.fibre_stretch_figure(
        {k: _final_stats(c) for k, c in curves.items()}, title="IMG-3: muscle-fibre stretch at full activation"))
    summary = {"kind": "aponeurosis_stiffness", "name": values["study"].get("name"), "n_nodes": int(vm.n_nodes),
               "scales": res.scales.tolist(), "final_force_N": res.final_force.tolist(),
               "final_median_stretch": res.final_median_stretch.tolist(), "checks": checks,
               "seconds": {"total": time.perf_counter() - t0}}
    folder.write_json("summary.json", summary)
    report(f"aponeurosis_stiffness: F = {np.round(res.final_force, 3).tolist()} N for s = {res.scales.tolist()}")
    return summary


@study("resolution_convergence", sections=_SECTIONS + ("convergence",), check=_model_problems,
       doc="IMG-2 (SPEC.md §9.2): the isometric force at two in-plane resolutions of the same label volume")
def run_resolution_convergence(config, folder, report) -> dict:
    from ..plots import image_studies as plots

    t0 = time.perf_counter()
    values = config.values
    k = values["convergence"]["refine"]
    out = {}
    for name, factor in (("coarse", 1), ("fine", k)):
        vm, mats = _build(values, report, refine=factor)
        out[name] = _isometric_run(values, report, vm, mats, name)
        _final_vtk(folder, out[name], f"final_{name}.vtu")
    res = ConvergenceResult(k, out["coarse"], out["fine"])
    c, f = res.coarse, res.fine
    folder.write_csv("convergence.csv", ["step", "activation", "force_coarse_N", "force_fine_N", "change"],
                     np.column_stack([np.arange(1, c.force.size + 1), c.activation, c.force, f.force, res.change]))
    folder.write_json("convergence.json", {"refine": k, "coarse": _curve_json(c), "fine": _curve_json(f),
                                           "change": res.change.tolist(), "max_change": res.max_change})
    folder.write_figure("force_activation.png", plots.force_activation_figure(
        {f"coarse ({c.n_nodes} nodes)": (c.activation, c.force), f"fine ({f.n_nodes} nodes)": (f.activation, f.force)},
        title=f"IMG-2: in-plane refinement x {k}"))
    summary = {"kind": "resolution_convergence", "name": values["study"].get("name"), "refine": k,
               "n_nodes": {"coarse": int(c.n_nodes), "fine": int(f.n_nodes)}, "max_change": res.max_change,
               "force_at_full_activation_N": {"coarse": float(c.force[-1]), "fine": float(f.force[-1])},
               "seconds": {"coarse": c.seconds, "fine": f.seconds, "total": time.perf_counter() - t0}}
    folder.write_json("summary.json", summary)
    report(f"resolution_convergence: max change {100 * res.max_change:.2f} % ({c.n_nodes} -> {f.n_nodes} nodes)")
    return summary


def _check_tendon(values: dict, problems) -> None:
    if "tendon" not in values["materials"]:
        problems.append("materials.tendon is required (e.g. tendon = \"tendon\", Table 3-2)")
    sp = values["tendon"]["spacing"]
    if sp[0] != sp[1]:
        problems.append(f"tendon.spacing = {sp}: the cylinder needs s_x = s_y")


@study("tendon_stretch", sections=("tendon", "materials", "solver"), check=_check_tendon,
       doc="IMG-1 (SPEC.md §9.2): the voxel tendon cylinder stretched axially; reaction force per step")
def run_tendon_stretch(config, folder, report) -> dict:
    from ..plots import image_studies as plots
    from ..vtk import write_voxels

    t0 = time.perf_counter()
    values = config.values
    tv, solver = values["tendon"], values["solver"]
    report(f"tendon_stretch: radius {tv['radius']:g} cm, length {tv['length']:g} cm, spacing {tv['spacing']} cm")
    res = tendon_stretch(tv["radius"], tv["length"], tv["spacing"], tv["stretch"],
                         material=_material(values["materials"]["tendon"]),
                         options=newton_options(solver, _progress(report, "tendon")),
                         threads=solver["threads"] or None)
    S = res.force.size
    folder.write_csv("tendon.csv", ["step", "displacement_cm", "force_N", "homogeneous_force_N"],
                     np.column_stack([np.arange(1, S + 1), res.displacement, res.force, res.homogeneous]))
    doc = {"units": {"displacement": "cm", "force": "N"}, "displacement_cm": res.displacement.tolist(),
           "force_N": res.force.tolist(), "homogeneous_force_N": res.homogeneous.tolist(),
           "area_cm2": res.area, "stretched_length_cm": res.length, "n_nodes": int(res.n_nodes),
           "newton_iterations": res.solve.step_iterations.tolist()}
    folder.write_json("tendon.json", doc)
    vm, sol = res.model, res.solve
    psi = sol.model.rk.shape_functions(vm.nodes, gradients=False).psi
    sigma = sol.nodal_stress()  # smoothed, with the wall tractions (issue 16)
    write_voxels(folder, (vm.nodes, np.asarray(vm.spacing)), {"displacement": psi @ sol.u, "cauchy_stress": sigma,
                                                               "labels": vm.labels}, name="final.vtu")
    folder.write_figure("tendon.png", plots.tendon_figure(res.displacement, res.force, res.homogeneous,
                                                          title="IMG-1: tendon cylinder"))
    summary = {"kind": "tendon_stretch", "name": values["study"].get("name"), **doc,
               "seconds": {"solve": res.seconds, "total": time.perf_counter() - t0}}
    folder.write_json("summary.json", summary)
    report(f"tendon_stretch: F = {res.force[-1]:.4g} N at {res.displacement[-1]:g} cm ({res.n_nodes} nodes)")
    return summary
