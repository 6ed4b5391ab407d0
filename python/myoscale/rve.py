"""RVE homogenisation of the fibre / connective-tissue microstructure (SPEC.md §10, eqs 6.1-6.11).

An RVE is a two-phase voxel model normalised to the unit cube: a segmented micrograph
(:meth:`RVE.from_micrograph`, SPEC.md §9.3) or the synthetic honeycomb (:meth:`RVE.honeycomb`,
§9.4) extruded along e3 (the fibre direction N = e3 at every node), one material per phase
(Tables 6-1 / 6-2 sets). Pixel / voxel (i, j, k) of an n_x x n_y x n_z label volume is the
grid node (i, j, k) / (n - 1) of the unit cube, so the boundary nodes lie on its faces (where the
affine condition acts, as in the 1D analogue of HOM-1), with SCNI box cells clipped to the cube;
an RVE with holes (``void_label``) uses voxel-centre nodes and voxel-box cells instead
(:class:`myoscale.model.VoxelModel`).

Given F0, :meth:`RVE.response` solves the RVE with the affine displacement u = (F0 - I) X on
the whole boundary (eq 6.1, a penalty term with per-point prescribed values), then C++
(``_core.homogenize``, myoscale/mechanics/homogenization.hpp) returns

* P̄ = (1/V) sum_L P(F~_L) V_L and F̄ = (1/V) sum_L F~_L V_L (eqs 6.2-6.3);
* the homogenised tangent A^h by the nine fluctuation problems K_T chi^(kl) = -G^(kl)
  (eqs 6.5-6.6) on the converged tangent, factored ONCE (CHOLMOD, or UMFPACK where an active
  RVE's tangent is indefinite) with nine solves.

:meth:`RVE.boundary_average_gradient` is the boundary form I + (1/V) sum_I u_I (x) ∫ Psi_I N dΓ,
equal to F̄ for any u (SCNI integration consistency, to round-off); :meth:`RVE.fd_tangent` the
central differences of P̄ (eq 6.9) that check A^h.

Macroscopic use: :class:`HomogenizedMaterial` evaluates P̄ and A^h on demand at macroscopic
points (in parallel over points on clones of the RVE, with a cache for repeated states);
:func:`tabulate_fibre_stretch` tabulates a stated deformation family (isochoric uniaxial
stretch along the fibre) with cubic Hermite interpolation, reporting its interpolation error.

Memory: an RVE of N nodes holds the voxel model (~10 kB per node), the mechanics model and its
tangent and factor (~60 kB per node measured on 10^3-10^4-node boxes; the factor grows faster
than N in 3D), plus 2 x 9 x 3N doubles (216 N bytes) for the nine right-hand sides and
solutions of A^h. Units (SPEC.md §0): stresses N/cm^2; the RVE is the unit cube (cm).
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional

import numpy as np

from . import _core
from . import _validate as v
from .errors import InputError, SolverError

__all__ = ["F0_TEST", "RVE", "HomogenizedResponse", "HomogenizedMaterial", "TabulatedMaterial",
           "tabulate_fibre_stretch", "uniaxial_fibre_stretch"]

#: SPEC.md §10 eq 6.10: the test macroscopic deformation of HOM-1 and the FD check.
F0_TEST = np.array([[1.049, 0.037, 0.0056], [0.028, 1.056, 0.033], [0.027, 0.097, 1.040]])

#: Bytes per node of an RVE (voxel model + mechanics model with tangent and factor + A^h's solves).
BYTES_PER_NODE = 10e3 + 60e3 + 216.0

FIBRE, CT = 1, 2  #: phase labels of :meth:`RVE.honeycomb` and :meth:`RVE.from_micrograph`


def _deformation(name: str, F0) -> np.ndarray:
    F = v.array(name, F0, shape=(3, 3))
    det = float(np.linalg.det(F))
    if not det > 0.0:
        raise InputError(f"{name} must have det > 0 (an admissible deformation gradient), got det {name} = {det:g}")
    return F


@dataclass
class HomogenizedResponse:
    """The homogenised response at F0: P (3, 3) = P̄, F (3, 3) = F̄ (volume averages), A9 (9, 9)
    = A^h in the layout A9[3i + J, 3k + L] = dP̄_iJ/dF0_kL (None when not computed), the RVE's
    converged state u (N, 3), its Newton iterations, the backend that factored K_T and the wall
    seconds of each part (newton, stress, tangent_assembly, factorize, solves)."""

    F0: np.ndarray
    P: np.ndarray
    F: np.ndarray
    A9: Optional[np.ndarray]
    u: np.ndarray = field(repr=False)
    newton_iterations: int = 0
    linear_backend: str = ""
    seconds: Dict[str, float] = field(default_factory=dict)

    @property
    def A(self) -> Optional[np.ndarray]:
        """A^h as A[i, J, k, L] (3, 3, 3, 3)."""
        return None if self.A9 is None else self.A9.reshape(3, 3, 3, 3)

    @property
    def tangent_seconds(self) -> float:
        """Cost of A^h after the stress: K_T and G assembly, one factorization, nine solves."""
        s = self.seconds
        return s.get("tangent_assembly", 0.0) + s.get("factorize", 0.0) + s.get("solves", 0.0)

    @property
    def stress_seconds(self) -> float:
        """Cost of P̄: the Newton solve of the RVE and the averages."""
        return self.seconds.get("newton", 0.0) + self.seconds.get("stress", 0.0)


class RVE:
    """A two-phase RVE on the unit cube (see the module docstring).

    labels: an (nx, ny) phase image extruded into ``n_layers`` layers along e3 (bool: True =
    fibre -> label 1, False = CT -> label 2; or integers) or an (nx, ny, nz) label volume.
    materials: {label: material or named set} for every node label. void_label: a label whose
    voxels are not nodes (holes; the remaining node set must be connected through its cells,
    separate fibre islands inside CT are connected through the CT). activation: {label: α in
    [0, 1]} (labels not listed: 0). fibre_direction: N of every node (SPEC.md §10: e3).
    penalty: β of the affine condition (default 1e3 E_max / s, SPEC.md §8). tol_R: Newton's
    residual tolerance (tight by default: the FD check of eq 6.9 reaches h ~ 1e-4 only when P̄ is
    converged to ~1e-12). load_steps: of a solve from u = 0 (a solve from ``initial`` takes
    one step). method / linear_solver: Newton's (myoscale.mechanics.NewtonOptions);
    tangent_solver: the linear solver that factors K_T once for A^h ("auto": CHOLMOD, UMFPACK
    when indefinite). dilation: RK support / spacing (default 1.5 on the grid, SPEC.md §8; 2 with
    holes, as VoxelModel). Memory: about BYTES_PER_NODE x N (checked before building).
    """

    def __init__(self, labels, materials: Mapping, *, n_layers: Optional[int] = None, void_label=None,
                 activation: Optional[Mapping] = None, fibre_direction=(0.0, 0.0, 1.0),
                 penalty: Optional[float] = None, tol_R: float = 1e-11, load_steps: int = 2,
                 method: str = "auto", linear_solver: str = "auto", tangent_solver: str = "auto",
                 threads: Optional[int] = None, dilation: Optional[float] = None):
        from .mechanics import MechanicsModel, NewtonOptions
        from .model import VoxelModel

        lab = self._labels(labels, n_layers)
        v.memory(f"an RVE of up to {lab.size} nodes", BYTES_PER_NODE * float(lab.size))
        if not isinstance(materials, Mapping) or not materials:
            raise InputError(f"materials must be a non-empty mapping label -> material, got {materials!r}")
        if void_label is not None and (isinstance(void_label, (bool, np.bool_))
                                       or not isinstance(void_label, (int, np.integer))):
            raise InputError(f"void_label must be an integer label or None, got {void_label!r}")
        node = np.ones(lab.shape, dtype=bool) if void_label is None else lab != int(void_label)
        present = sorted(set(np.unique(lab[node]).tolist()))
        if not present:
            raise InputError(f"labels: every voxel has the void label {void_label}: the RVE has no node")
        missing = [lb for lb in present if lb not in materials]
        if missing:
            raise InputError(f"materials: no material for label(s) {missing} (labels of the RVE: {present})")
        _connected(node)
        n = int(node.sum())
        self.threads = threads
        v.threads("threads", threads)
        fd = v.array("fibre_direction", fibre_direction, shape=(3,))
        if not np.linalg.norm(fd) > 0:
            raise InputError(f"fibre_direction must not be zero, got {fd.tolist()}")
        self.shape = lab.shape
        self.labels_volume = lab
        self.void_label = void_label
        self.grid = void_label is None
        if self.grid:
            # nodes on the unit cube's grid (node (i, j, k) at (i, j, k) / (n - 1): boundary nodes lie on
            # the faces, where the affine condition applies), box cells clipped to the cube (SPEC.md §7.3)
            from .meshfree import grid_nodes

            spacing = 1.0 / (np.array(lab.shape, dtype=float) - 1.0)
            nodeset = grid_nodes(lab.shape, spacing, dilation=1.5 if dilation is None else v.positive("dilation", dilation))
            node_labels = lab.ravel()
            make = lambda mats, alpha: MechanicsModel(  # noqa: E731
                nodeset, mats, labels=node_labels, fibres=np.tile(fd / np.linalg.norm(fd), (n, 1)),
                activation=alpha, threads=threads)
        else:
            # holes: voxel-centre nodes on the mask, voxel-box cells (myoscale.model.VoxelModel). The
            # cells stay clipped at the box of the outer voxel centres (pad=False): the affine condition
            # acts on those surface nodes, so the averaged domain is the one they bound (average-F identity)
            spacing = 1.0 / np.array(lab.shape, dtype=float)
            tissues = {int(lb): "muscle" if lb == FIBRE else "connective" for lb in present}
            tissues[int(void_label)] = "background"
            fib = np.broadcast_to(fd / np.linalg.norm(fd), lab.shape + (3,))
            self.voxels = VoxelModel(lab, spacing, tissues, fib, origin=0.5 * spacing, threads=threads, pad=False,
                                     dilation=2.0 if dilation is None else v.positive("dilation", dilation))
            node_labels = self.voxels.labels
            make = lambda mats, alpha: self.voxels.mechanics(mats, activation=alpha, threads=threads)  # noqa: E731
        self.spacing = tuple(float(x) for x in spacing)
        alpha = None
        if activation:
            if not isinstance(activation, Mapping):
                raise InputError(f"activation must be a mapping label -> alpha in [0, 1], got {activation!r}")
            alpha = np.zeros(n)
            for lb, a in activation.items():
                alpha[node_labels == int(lb)] = v.in_range(f"activation[{lb}]", a, 0.0, 1.0)
        self.materials = {int(lb): materials[lb] for lb in present}
        self.model = make(self.materials, alpha)
        self.penalty = self.model.default_penalty() if penalty is None else v.positive("penalty", penalty)
        self.options = NewtonOptions(load_steps=v.positive_int("load_steps", load_steps), tol_R=tol_R,
                                     penalty=self.penalty, method=method, linear_solver=linear_solver,
                                     threads=threads, store_states=False)
        self._tangent_options = _core.HomogenizationOptions(tangent=True, linear_solver=tangent_solver,
                                                            threads=v.threads("threads", threads))
        self._where = self.plane(None) if self.grid else self.voxels.where("surface")
        self._boundary = None
        self._lock = threading.Lock()
        self._init = dict(labels=lab, materials=materials, void_label=void_label, activation=activation,
                          fibre_direction=fd, penalty=penalty, tol_R=tol_R, load_steps=load_steps, method=method,
                          linear_solver=linear_solver, tangent_solver=tangent_solver, threads=threads,
                          dilation=dilation)

    # -- construction ------------------------------------------------------------------------
    @staticmethod
    def _labels(labels, n_layers) -> np.ndarray:
        a = np.asarray(labels)
        if a.ndim == 2:
            from .imaging.segmentation import extrude

            if n_layers is None:
                raise InputError("n_layers is required with a 2D phase image (the layers of the extrusion along e3)")
            if a.dtype.kind not in "biu":
                raise InputError(f"labels must be a bool fibre mask or integer labels, got dtype {a.dtype}")
            return np.asarray(extrude(a, n_layers, fibre_label=FIBRE, ct_label=CT)[0].data, dtype=np.int64)
        if a.ndim == 3:
            if n_layers is not None:
                raise InputError("n_layers applies to a 2D phase image only (labels is a 3D volume)")
            if a.dtype.kind not in "iu":
                raise InputError(f"labels must be an integer volume, got dtype {a.dtype}")
            if min(a.shape) < 2:
                raise InputError(f"labels must have at least 2 voxels per direction, got shape {a.shape}")
            return a if a.dtype == np.int64 else a.astype(np.int64)
        raise InputError(f"labels must be a 2D phase image or a 3D label volume, got shape {a.shape}")

    @classmethod
    def honeycomb(cls, n: int = 81, n_layers: int = 8, walls="medium", seed: int = 0, *, ct="ct_medium",
                  fibre="muscle_matrix_table6_2", **kw) -> "RVE":
        """The honeycomb RVE of SPEC.md §9.4 (n x n pixels, walls thin/medium/thick or t) extruded
        into n_layers along e3: fibre phase (label 1) ``fibre``, CT walls (label 2) ``ct``."""
        from .imaging.phantoms import honeycomb

        ct_mask = honeycomb(n, walls, seed)
        return cls(~ct_mask, {FIBRE: fibre, CT: ct}, n_layers=n_layers, **kw)

    @classmethod
    def from_micrograph(cls, image, n_layers: int, *, fibre="muscle_matrix_table6_2", ct="ct_medium",
                        segmentation: Optional[Mapping] = None, **kw) -> "RVE":
        """The RVE of a grey micrograph (SPEC.md §9.3: Chan-Vese segmentation, extrusion along e3).
        segmentation: keywords of myoscale.imaging.segment_micrograph. ``image`` may also be a
        finished myoscale.imaging.Segmentation. A micrograph that segments into one phase only is
        refused (InputError): it has no microstructure to homogenise."""
        from .imaging.segmentation import Segmentation, segment_micrograph

        seg = image if isinstance(image, Segmentation) else segment_micrograph(image, **dict(segmentation or {}))
        mask = np.asarray(seg.fibre, dtype=bool)
        frac = float(mask.mean())
        if frac in (0.0, 1.0):
            raise InputError(f"image: the micrograph segments into one phase only ({'fibre' if frac else 'CT'} "
                             "everywhere): no fibre / connective-tissue microstructure to homogenise")
        return cls(mask, {FIBRE: fibre, CT: ct}, n_layers=n_layers, **kw)

    def clone(self) -> "RVE":
        """An independent RVE with the same definition (for parallel evaluation)."""
        return RVE(**self._init)

    def plane(self, axis: Optional[int], side: int = 0):
        """where(x) of the boundary plane x_axis = side (0 or 1) of the grid RVE, or (axis None) of
        the whole boundary: the plane's nodes and its boundary-face points."""
        if not self.grid:
            raise InputError("plane: an RVE with a void label has no planar faces (use rve.voxels.where)")
        tol = 1e-9
        if axis is None:
            return lambda x: np.any((np.asarray(x) <= tol) | (np.asarray(x) >= 1.0 - tol), axis=1)
        if axis not in (0, 1, 2) or side not in (0, 1):
            raise InputError(f"plane: axis must be 0, 1, 2 and side 0 or 1, got {axis!r}, {side!r}")
        return lambda x: np.abs(np.asarray(x)[:, axis] - float(side)) <= tol

    @property
    def n_nodes(self) -> int:
        return self.model.n_nodes

    @property
    def ct_fraction(self) -> float:
        """Volume fraction of the CT phase (label 2)."""
        return float(np.mean(self.labels_volume == CT))

    # -- the affine problem ------------------------------------------------------------------
    def conditions(self, F0):
        """The affine penalty condition u = (F0 - I) X on the whole boundary (eq 6.1)."""
        from .mechanics import prescribed

        G = _deformation("F0", F0) - np.eye(3)
        return [prescribed(self._where, lambda x: x @ G.T, "xyz", name="boundary")]

    def solve(self, F0, initial=None, options=None):
        """The RVE's Newton solve under the affine condition; returns the SolveResult
        (SolverError if Newton fails). initial: a state (N, 3) to start from (one load step)."""
        from dataclasses import replace

        conds = self.conditions(F0)
        opts = self.options if options is None else options
        if initial is not None:
            opts = replace(opts, load_steps=1)
        res = self.model.solve(conds, options=opts, initial=initial)
        if not res.converged:
            raise SolverError(f"RVE: Newton did not converge at F0 = {np.asarray(F0).tolist()} ({res.message})")
        return res

    def response(self, F0, tangent: bool = True, initial=None) -> HomogenizedResponse:
        """P̄, F̄ and (tangent) A^h at F0 (see the module docstring). initial: a state to start
        Newton from (a neighbouring F0's ``response(...).u``); default zero, ramped in
        ``load_steps``. Ctrl-C raises myoscale.Interrupted."""
        import time

        F0 = _deformation("F0", F0)
        tangent = v.flag("tangent", tangent)
        u0 = None if initial is None else v.array("initial", initial, shape=(self.n_nodes, 3))
        with self._lock:
            t0 = time.perf_counter()
            res = self.solve(F0, u0)
            t_newton = time.perf_counter() - t0
            o = self._tangent_options
            if not tangent:
                o = _core.HomogenizationOptions(tangent=False, linear_solver=o.linear_solver, threads=o.threads)
            d = _core.homogenize(res.problem, np.ascontiguousarray(res.u.ravel()), 1.0, o)
        return HomogenizedResponse(
            F0=F0, P=d["P"], F=d["F"], A9=d["A"], u=res.u, newton_iterations=int(res.step_iterations.sum()),
            linear_backend=d["linear_backend"],
            seconds={"newton": t_newton, "stress": d["stress_seconds"], "tangent_assembly": d["assembly_seconds"],
                     "factorize": d["factorize_seconds"], "solves": d["solve_seconds"]})

    def stress(self, F0, initial=None) -> np.ndarray:
        """P̄ (3, 3) at F0 (no tangent)."""
        return self.response(F0, tangent=False, initial=initial).P

    def fd_tangent(self, F0, h: float, initial=None) -> np.ndarray:
        """Central differences of P̄ (eq 6.9): A^fd9[3i + J, 3k + l] = [P̄_iJ(F0 + h E^(kl)) -
        P̄_iJ(F0 - h E^(kl))] / (2h), each solve started from ``initial`` (e.g. the state at F0)."""
        F0 = _deformation("F0", F0)
        h = v.positive("h", h)
        A = np.empty((9, 9))
        for kl in range(9):
            E = np.zeros(9)
            E[kl] = h
            E = E.reshape(3, 3)
            A[:, kl] = ((self.stress(F0 + E, initial) - self.stress(F0 - E, initial)) / (2.0 * h)).ravel()
        return A

    def boundary_average_gradient(self, u) -> np.ndarray:
        """I + (1/V) sum_q w_q u^h(x_q) (x) N_q over the boundary faces (3, 3): equals F̄ for any u."""
        u = v.array("u", u, shape=(self.n_nodes, 3))
        if self._boundary is None:
            c = self.model.cells
            b = c.boundary
            psi = self.model.rk.shape_functions(c.points[b], gradients=False).psi.tocsr()
            psi.sort_indices()
            self._boundary = ((np.ascontiguousarray(psi.indptr, dtype=np.int64),
                               np.ascontiguousarray(psi.indices, dtype=np.int64),
                               np.ascontiguousarray(psi.data, dtype=float)),
                              np.ascontiguousarray(c.weights[b]), np.ascontiguousarray(c.normals[b]),
                              float(np.sum(c.volumes)))
        psi, w, nrm, vol = self._boundary
        return _core.boundary_average_gradient(psi, self.n_nodes, w, nrm, vol, np.ascontiguousarray(u.ravel()))

    def average_gradient(self, u) -> np.ndarray:
        """F̄ = (1/V) sum_L F~_L V_L (3, 3) of an arbitrary state u (N, 3)."""
        u = v.array("u", u, shape=(self.n_nodes, 3))
        F = self.model.deformation_gradients(u)
        w = self.model.cells.volumes
        return np.tensordot(w, F, axes=(0, 0)) / np.sum(w)

    def __repr__(self) -> str:
        return f"RVE({self.shape} voxels, {self.n_nodes} nodes, CT fraction {self.ct_fraction:.3f})"


def _connected(node: np.ndarray) -> None:
    """InputError unless the node voxels form one face-connected set (cells share faces)."""
    from scipy import ndimage

    lab, k = ndimage.label(node)  # 6-connectivity in 3D: cells sharing a face
    if k > 1:
        sizes = np.bincount(lab.ravel())[1:]
        raise InputError(f"labels: the node set is not connected through its cells: {k} separate parts of "
                         f"{sorted(sizes.tolist(), reverse=True)[:6]} voxels (the void label cuts the RVE); "
                         "separate fibres inside connective tissue are fine, separate pieces of the RVE are not")


# ------------------------------------------------------------------------- macroscopic use
class HomogenizedMaterial:
    """The RVE as a material at macroscopic points: P̄(F) and A^h(F) evaluated on demand.

    evaluate(F) solves the RVE at each distinct F of the batch, in parallel over points on
    ``workers`` clones of the RVE (threads; the C++ solves release the GIL), each from u = 0
    (so a result does not depend on which worker computed it); results are cached by the exact
    bytes of F (``cache_size`` entries, least recently used dropped), so a Newton iteration of
    the macroscopic model that revisits a state costs nothing. Memory: ``workers`` RVEs plus
    (9 + 81) x 8 bytes per cached state.
    """

    def __init__(self, rve: RVE, workers: int = 1, cache_size: int = 4096):
        if not isinstance(rve, RVE):
            raise InputError(f"rve must be a myoscale.rve.RVE, got {type(rve).__name__}")
        self.rve = rve
        self.workers = v.positive_int("workers", workers)
        self.cache_size = v.positive_int("cache_size", cache_size, minimum=0)
        self._pool = [rve]
        self._cache: "OrderedDict[bytes, tuple]" = OrderedDict()
        self.evaluations = 0  #: RVE solves done (cache misses)
        self.hits = 0

    def evaluate(self, F):
        """(P (n, 3, 3), A9 (n, 9, 9)) at the deformation gradients F (n, 3, 3) (or one (3, 3))."""
        a = v.array("F", F)
        single = a.shape == (3, 3)
        a = a.reshape(1, 3, 3) if single else a
        if a.ndim != 3 or a.shape[1:] != (3, 3):
            raise InputError(f"F must be (3, 3) or (n, 3, 3), got shape {a.shape}")
        for p in range(a.shape[0]):
            _deformation(f"F[{p}]", a[p])
        keys = [np.ascontiguousarray(f).tobytes() for f in a]
        todo = list(dict.fromkeys(k for k in keys if k not in self._cache))
        if todo:
            while len(self._pool) < min(self.workers, len(todo)):
                self._pool.append(self.rve.clone())
            chunks = [todo[w::len(self._pool)] for w in range(len(self._pool))]

            def run(w):
                out = []
                for k in chunks[w]:
                    r = self._pool[w].response(np.frombuffer(k).reshape(3, 3))
                    out.append((k, r.P, r.A9))
                return out

            if len(self._pool) == 1:
                results = [run(0)]
            else:
                with ThreadPoolExecutor(len(self._pool)) as ex:
                    results = list(ex.map(run, range(len(self._pool))))
            for chunk in results:
                for k, P, A in chunk:
                    self._cache[k] = (P, A)
                    self.evaluations += 1
        self.hits += len(keys) - len(todo)
        P = np.stack([self._cache[k][0] for k in keys])
        A = np.stack([self._cache[k][1] for k in keys])
        for k in keys:
            self._cache.move_to_end(k)
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return (P[0], A[0]) if single else (P, A)


def uniaxial_fibre_stretch(stretch) -> np.ndarray:
    """The deformation family of :func:`tabulate_fibre_stretch`: F = diag(λ^-1/2, λ^-1/2, λ)
    (isochoric uniaxial stretch along the fibre e3), (n, 3, 3) for λ (n,)."""
    lam = np.atleast_1d(v.array("stretch", stretch))
    if lam.ndim != 1 or np.any(lam <= 0):
        raise InputError(f"stretch must be positive stretches λ, got {np.asarray(stretch).tolist()}")
    F = np.zeros((lam.size, 3, 3))
    F[:, 0, 0] = F[:, 1, 1] = lam ** -0.5
    F[:, 2, 2] = lam
    return F


@dataclass
class TabulatedMaterial:
    """P̄ along the family F(λ) = diag(λ^-1/2, λ^-1/2, λ) tabulated at ``stretches`` with dP̄/dλ
    from A^h, interpolated by cubic Hermite splines (exact at the nodes, O(Δλ^4)).
    ``interpolation_error``: max |P_interp - P̄_RVE| / max|P̄| at the interval midpoints
    (measured by RVE solves when tabulated with check=True, else None). Queries outside
    [stretches[0], stretches[-1]] raise InputError."""

    stretches: np.ndarray
    P: np.ndarray
    dP: np.ndarray
    interpolation_error: Optional[float] = None

    def stress(self, stretch) -> np.ndarray:
        """P̄ (n, 3, 3) at the stretches λ (n,) of the family."""
        lam = np.atleast_1d(v.array("stretch", stretch))
        lo, hi = float(self.stretches[0]), float(self.stretches[-1])
        out = np.flatnonzero((lam < lo) | (lam > hi))
        if out.size:
            raise InputError(f"stretch = {lam[out[0]]:g} is outside the tabulated range [{lo:g}, {hi:g}] of the "
                             "homogenised material")
        x = self.stretches
        k = np.clip(np.searchsorted(x, lam, side="right") - 1, 0, x.size - 2)
        h = x[k + 1] - x[k]
        t = ((lam - x[k]) / h)[:, None, None]
        h00, h10 = 2 * t ** 3 - 3 * t ** 2 + 1, t ** 3 - 2 * t ** 2 + t
        h01, h11 = -2 * t ** 3 + 3 * t ** 2, t ** 3 - t ** 2
        hh = h[:, None, None]
        return h00 * self.P[k] + h10 * hh * self.dP[k] + h01 * self.P[k + 1] + h11 * hh * self.dP[k + 1]


def tabulate_fibre_stretch(rve: RVE, stretches, check: bool = True) -> TabulatedMaterial:
    """Tabulate the RVE along F(λ) = diag(λ^-1/2, λ^-1/2, λ) (see :class:`TabulatedMaterial`);
    each solve starts from the previous stretch's state (continuation). check: also solve at
    the midpoints and report the interpolation error."""
    if not isinstance(rve, RVE):
        raise InputError(f"rve must be a myoscale.rve.RVE, got {type(rve).__name__}")
    lam = v.array("stretches", stretches, ndim=1)
    if lam.size < 2 or np.any(np.diff(lam) <= 0):
        raise InputError("stretches must be at least 2 strictly increasing stretches")
    check = v.flag("check", check)
    Fs = uniaxial_fibre_stretch(lam)
    dF = np.zeros((lam.size, 3, 3))
    dF[:, 0, 0] = dF[:, 1, 1] = -0.5 * lam ** -1.5
    dF[:, 2, 2] = 1.0
    P, dP, u = [], [], None
    for k in range(lam.size):
        r = rve.response(Fs[k], initial=u)
        u = r.u
        P.append(r.P)
        dP.append((r.A9 @ dF[k].ravel()).reshape(3, 3))
    tab = TabulatedMaterial(lam, np.array(P), np.array(dP))
    if check:
        mid = 0.5 * (lam[1:] + lam[:-1])
        exact = np.array([rve.stress(F) for F in uniaxial_fibre_stretch(mid)])
        tab.interpolation_error = float(np.max(np.abs(tab.stress(mid) - exact)) / np.max(np.abs(tab.P)))
    return tab
