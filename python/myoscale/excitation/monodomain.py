"""FitzHugh-Nagumo in 1D/2D/3D tissue by the RK Galerkin method, anisotropic (SPEC.md §1.5).

Model (weak form, zero flux; dimensionless V, W; with set S3 t in ms, x in cm)::

    ∫ w dV/dt + c1 ∫ ∇w·D∇V = ∫ w [c2 V - c3 V**3/3 + c4 W + Is],   dW/dt = -(V - a + b W)/c5

V^h = Σ Ψ_I d_I with RK shape functions (cubic B-spline, linear basis, box
supports of dilation 1.5: :mod:`myoscale.meshfree`); D = R diag(d11, d22, d33) R^T
follows the fibre e1 at every quadrature point (e2 = normalise(e1 × the axis
least aligned with e1), e3 = e1 × e2). Gauss quadrature (3 points per
direction) on box cells that tile the domain: the cells between the nodes of
a grid (:meth:`Monodomain.box`) or the voxel boxes of an image mask
(:meth:`Monodomain.voxels`). W lives at the quadrature points. Stimulus zones
(:func:`slab`, :func:`box`, :func:`ball`, :func:`points`) carry their own
quadrature; events (time, zone) switch a zone on for ``stimulus_duration``.

Time stepping: forward Euler (eq 8.9) with the row-sum lumped mass (default) or
the consistent mass; ``scheme="imex"`` [extension] treats diffusion implicitly
(CG) and the reaction explicitly, so its step is limited by the reaction only.
The forward-Euler bound dt_c = 2/(λ_max(M^-1 c1 K) + max|f'|) comes from a power
iteration at start-up; ``dt=None`` takes min(dt_max, 0.9 dt_c) (§1.5), a given
dt above the bound is a ``StabilityError`` naming it.

Memory (3D grid, dilation 1.5: 64 nodes cover a cell, 125 nonzero entries per
matrix row): about 3 KB per node with the lumped mass (measured 2.8 KB on the
3D-1 box, 3.1 KB on a 47^3 grid: K 1.5 KB, the cells' node lists and result
positions 0.5 KB, W 0.2 KB, Ψ at the nodes; the Ψ values at the quadrature
points are shared by the cells whose blocks agree, 27 blocks on a box grid),
1 KB more with the consistent mass; a 10^4-node model ~ 30 MB, 10^5 ~ 330 MB.
The C++ core checks the estimate against the memory budget before allocating.

All loops are C++ (``myoscale._core.monodomain_*``); this module checks types
and shapes and wraps results.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np
import scipy.sparse as sp

from .. import _core
from .. import _validate as v
from ..errors import InputError, interrupted
from ..meshfree.rk import GridInfo, NodeSet, RKApproximation, RKParameters, grid_nodes
from ..parameters import as_struct
from ..signals import first_crossing

__all__ = [
    "MonodomainParameters",
    "Monodomain",
    "MonodomainResult",
    "StabilityBound",
    "slab",
    "box",
    "ball",
    "points",
    "fibre_triad",
    "conductivity_tensor",
    "write_vtk",
    "MASS_KINDS",
    "SCHEMES",
]

MASS_KINDS = ("lumped", "consistent")
SCHEMES = ("euler", "imex")

#: d11, d22, d33 of SPEC §1.5 (the bound C++ struct from its table; defaults 1, 0.1, 0.1).
MonodomainParameters = _core.MonodomainParameters

_INF = float("inf")


# ------------------------------------------------------------------ zones

def slab(axis: int, lo: float, hi: float, dim: int = 3):
    """The zone lo <= x_axis <= hi (all other coordinates), e.g. ``slab(1, 11.5, 12.5)`` = |y - 12| <= 0.5."""
    dim = v.positive_int("dim", dim)
    if dim > 3:
        raise InputError(f"dim must be 1, 2 or 3, got {dim}")
    axis = v.positive_int("axis", axis, minimum=0)
    if axis >= dim:
        raise InputError(f"axis must be < dim ({dim}), got {axis}")
    lo_, hi_ = v.finite("lo", lo), v.finite("hi", hi)
    if not lo_ <= hi_:
        raise InputError(f"slab: lo must be <= hi, got {lo_} > {hi_}")
    a, b = [-_INF] * dim, [_INF] * dim
    a[axis], b[axis] = lo_, hi_
    return _core.StimulusZone(shape="box", lo=a, hi=b)


def box(lo, hi):
    """The zone lo <= x <= hi (corners of dim entries)."""
    a = v.array("lo", lo, ndim=1, finite=False)
    b = v.array("hi", hi, shape=a.shape, finite=False)
    if np.isnan(a).any() or np.isnan(b).any() or not (a <= b).all():
        raise InputError(f"box: lo must be <= hi in every direction (no NaN), got {a.tolist()} and {b.tolist()}")
    return _core.StimulusZone(shape="box", lo=a.tolist(), hi=b.tolist())


def ball(center, radius: float):
    """The zone |x - center| <= radius (an NMJ ending with r_s = radius, §1.5)."""
    c = v.array("center", center, ndim=1)
    return _core.StimulusZone(shape="ball", center=c.tolist(), radius=v.positive("radius", radius))


def points(centers, radius: float = 0.5):
    """One ball zone of radius r_s (default 0.5 cm, §1.5) per row of centers (n, dim)."""
    c = v.array("centers", centers, ndim=2, min_size=1)
    r = v.positive("radius", radius)
    return [_core.StimulusZone(shape="ball", center=row.tolist(), radius=r) for row in c]


# ------------------------------------------------------------------ helpers

def fibre_triad(e1):
    """(e2, e3) completing the unit 3-vector e1 to an orthonormal triad (§1.5)."""
    e = _unit("e1", e1, 3)
    e2, e3 = _core.monodomain_triad(e.tolist())
    return np.array(e2), np.array(e3)


def conductivity_tensor(e1, conductivity=None) -> np.ndarray:
    """D = R D_loc R^T for the unit fibre e1 (1, 2 or 3 entries)."""
    e = v.array("e1", e1, ndim=1)
    if e.size not in (1, 2, 3):
        raise InputError(f"e1 must have 1, 2 or 3 entries, got {e.size}")
    e = _unit("e1", e, e.size)
    return _core.monodomain_conductivity(_conductivity(conductivity), e)


def _unit(name, e, dim):
    a = v.array(name, e, shape=(dim,))
    n = float(np.linalg.norm(a))
    if abs(n - 1.0) > 1e-6:
        raise InputError(f"{name} must be a unit vector, got norm {n}")
    return a


def _conductivity(c):
    return as_struct(MonodomainParameters, c, name="conductivity")


def _fhn(params):
    return as_struct(_core.FhnParameters, params)


@dataclass
class StabilityBound:
    """λ_max(M^-1 c1 K) (power iteration), max|f'| and the step bound of a scheme; dt is the step taken."""

    lambda_max: float
    iterations: int
    max_abs_fprime: float
    dt_bound: float
    dt: float

    @classmethod
    def _from(cls, d):
        return cls(float(d["lambda_max"]), int(d["iterations"]), float(d["max_abs_fprime"]), float(d["dt_bound"]),
                   float(d["dt"]))


@dataclass
class MonodomainResult:
    """Result of :meth:`Monodomain.run`.

    arrival (N,): first downward crossing of `level` by V^h(x_I) (NaN: none);
    crossings (N,): how many times each node fired; probe_v (steps_done + 1, P):
    V^h at the probes at t_n = n dt; snapshots_v (S, N) at snapshot_times.
    """

    arrival: np.ndarray
    crossings: np.ndarray
    probe_v: np.ndarray
    times: np.ndarray
    snapshot_times: np.ndarray
    snapshots_v: np.ndarray
    stability: StabilityBound
    dt: float
    n_steps: int
    steps_done: int
    interrupted: bool
    cg_iterations: int
    v_final: np.ndarray
    d_final: np.ndarray
    w_final: np.ndarray

    def probe_arrival(self, j: int, interpolate: bool = False, level: float = 0.0) -> float:
        """First downward crossing of `level` at probe j (t_{n+1} of the crossing step, or interpolated)."""
        j = v.positive_int("j", j, minimum=0)
        if j >= self.probe_v.shape[1]:
            raise InputError(f"probe index {j} out of range ({self.probe_v.shape[1]} probes)")
        return float(first_crossing(self.times, self.probe_v[:, j], level=level, direction="down",
                                    interpolate=v.flag("interpolate", interpolate)))


class Monodomain:
    """The assembled RK-Galerkin FHN over a node set and box integration cells (SPEC §1.5).

    nodeset: a meshfree NodeSet; cell_lo, cell_hi (C, dim): the cells; fibres:
    (N, dim) unit vectors per node (``fibres_at="nodes"``, interpolated and
    renormalised at the quadrature points) or (Q, dim) per quadrature point
    (``"quadrature"``, Q = C * gauss**dim, cell-major), or one unit vector for
    all; ignored in 1D. conductivity: d11, d22, d33 (a mapping,
    ``myoscale.Parameters("monodomain", ...)`` or :data:`MonodomainParameters`).
    mass: "lumped" (default) or "consistent" (fixed at assembly).
    """

    def __init__(self, nodeset: NodeSet, cell_lo, cell_hi, fibres=None, *, conductivity=None, mass: str = "lumped",
                 fibres_at: str = "nodes", gauss: int = 3, rk_parameters: Optional[RKParameters] = None,
                 threads: Optional[int] = None):
        if not isinstance(nodeset, NodeSet):
            raise InputError(f"nodeset must be a myoscale.meshfree.NodeSet, got {type(nodeset).__name__}")
        self._rk = RKApproximation(nodeset, rk_parameters)
        dim = nodeset.dim
        lo = v.array("cell_lo", cell_lo, shape=(None, dim))
        hi = v.array("cell_hi", cell_hi, shape=lo.shape)
        if lo.shape[0] < 1:
            raise InputError("cell_lo must have at least one cell")
        v.choice("mass", mass, MASS_KINDS)
        v.choice("fibres_at", fibres_at, ("nodes", "quadrature"))
        gauss = v.positive_int("gauss", gauss)
        self._threads = v.threads("threads", threads)
        n_rows = nodeset.n_nodes if fibres_at == "nodes" else lo.shape[0] * gauss ** dim
        f = None
        if dim > 1:
            if fibres is None:
                raise InputError(f"fibres are required in {dim}D (a unit vector or one per "
                                 f"{'node' if fibres_at == 'nodes' else 'quadrature point'})")
            f = v.array("fibres", fibres)
            if f.shape == (dim,):
                f = np.ascontiguousarray(np.broadcast_to(f, (n_rows, dim)))
            if f.shape != (n_rows, dim):
                raise InputError(f"fibres must have shape ({dim},) or ({n_rows}, {dim}), got {f.shape}")
        self.conductivity = _conductivity(conductivity)
        opts = _core.MonodomainAssemblyOptions(gauss=gauss, mass=mass, fibres_at=fibres_at, threads=self._threads)
        self.cell_lo, self.cell_hi = lo, hi
        self.nodeset = nodeset
        self.mass_kind = mass
        self._sys = _core.monodomain_assemble(rk=self._rk._core, cell_lo=lo, cell_hi=hi, fibres=f,
                                              conductivity=self.conductivity, options=opts)

    # ---------------------------------------------------------- constructors
    @classmethod
    def box(cls, shape: Sequence[int], spacing, origin=None, fibres=None, *, dilation: float = 1.5, **kw) -> "Monodomain":
        """A box grid of nodes (shape, spacing, origin) with the cells between the nodes (GAL-1, 3D-1)."""
        ns = grid_nodes(shape, spacing, origin, dilation=dilation)
        g = ns.grid
        lo, hi = _grid_cells(g)
        return cls(ns, lo, hi, fibres, **kw)

    @classmethod
    def voxels(cls, nodes, spacing, fibres=None, *, dilation: float = 1.5, **kw) -> "Monodomain":
        """Nodes at voxel centres of an image mask (N, dim) with their voxel boxes as cells."""
        x = v.array("nodes", nodes, ndim=2, min_size=2)
        dim = x.shape[1]
        s = np.atleast_1d(v.array("spacing", spacing))
        if s.size == 1:
            s = np.repeat(s, dim)
        if s.shape != (dim,) or not (s > 0).all():
            raise InputError(f"spacing must be one positive number or {dim}, got {np.asarray(spacing).tolist()}")
        d = v.positive("dilation", dilation)
        ns = NodeSet(x, np.ascontiguousarray(np.tile(d * s, (x.shape[0], 1))))
        return cls(ns, x - 0.5 * s, x + 0.5 * s, fibres, **kw)

    # ---------------------------------------------------------- properties
    @property
    def dim(self) -> int:
        return int(self._sys.dim)

    @property
    def n_nodes(self) -> int:
        return int(self._sys.n_nodes)

    @property
    def nodes(self) -> np.ndarray:
        return self.nodeset.nodes

    @property
    def n_quadrature(self) -> int:
        return int(self._sys.n_quadrature)

    @property
    def memory_bytes(self) -> float:
        """Bytes the assembled operators hold."""
        return float(self._sys.memory_bytes())

    @property
    def lumped_mass(self) -> np.ndarray:
        return self._sys.lumped_mass

    @property
    def quadrature_points(self) -> np.ndarray:
        return self._sys.quadrature_points

    def stiffness(self) -> sp.csr_matrix:
        """K_IJ = ∫ ∇Ψ_I·D∇Ψ_J (without c1)."""
        return _to_scipy(self._sys.stiffness())

    def mass(self) -> sp.csr_matrix:
        """Consistent M (mass="consistent" only)."""
        return _to_scipy(self._sys.mass())

    def shape_at_nodes(self) -> sp.csr_matrix:
        """Ψ_J(x_I): V^h at the nodes = this @ d."""
        return _to_scipy(self._sys.psi_nodes())

    # ---------------------------------------------------------- runs
    def _options(self, *, scheme="euler", dt=None, dt_max=0.003, t_end=0.0, stimulus_current=-20.0,
                 stimulus_duration=1.0, event_times=None, event_zones=None, level=0.0, interpolate=True,
                 snapshot_times=(), threads=None):
        v.choice("scheme", scheme, SCHEMES)
        dtv = 0.0 if dt is None else v.positive("dt", dt)
        times = np.zeros(0) if event_times is None else v.array("event_times", event_times, ndim=1)
        if event_zones is None:
            zones = np.zeros(0, dtype=np.int64)
        else:
            z = np.asarray(event_zones)
            if z.ndim != 1 or (z.size and z.dtype.kind not in "iu"):
                raise InputError(f"event_zones must be a 1D array of zone indices, got {z.dtype} shape {z.shape}")
            zones = z.astype(np.int64)
        if times.size != zones.size:
            raise InputError(f"event_times and event_zones must have the same length ({times.size} vs {zones.size})")
        if times.size:
            v.increasing("event_times", times, strict=False)
        snaps = v.array("snapshot_times", snapshot_times, ndim=1)
        return _core.MonodomainOptions(
            scheme=scheme, dt=dtv, dt_max=v.positive("dt_max", dt_max), t_end=v.nonnegative("t_end", t_end),
            stimulus_current=v.finite("stimulus_current", stimulus_current),
            stimulus_duration=v.nonnegative("stimulus_duration", stimulus_duration),
            event_times=times.tolist(), event_zones=[int(z) for z in zones], level=v.finite("level", level),
            interpolate=v.flag("interpolate", interpolate), snapshot_times=snaps.tolist(),
            threads=self._threads if threads is None else v.threads("threads", threads))

    def stability(self, params="S3", *, scheme: str = "euler", dt: Optional[float] = None,
                  dt_max: float = 0.003) -> StabilityBound:
        """λ_max(M^-1 c1 K) by power iteration and the step bound (StabilityError if dt exceeds it)."""
        o = self._options(scheme=scheme, dt=dt, dt_max=dt_max)
        return StabilityBound._from(_core.monodomain_stability(self._sys, _fhn(params), o))

    def zone_loads(self, zones, zone_gauss: Optional[int] = None) -> sp.csr_matrix:
        """b_z,I = ∫_zone Ψ_I (zones x nodes); zone_gauss points per direction (default 8 in 1D, 4 else)."""
        zs = self._zones(zones)
        return _to_scipy(self._loads(zs, zone_gauss).to_tuple())

    def zone_node_counts(self, zones) -> np.ndarray:
        """Number of nodes inside each zone."""
        return np.asarray(_core.monodomain_zone_node_counts(self._sys, self._zones(zones)), dtype=np.int64)

    def _zones(self, zones):
        if isinstance(zones, _core.StimulusZone):
            zones = [zones]
        if isinstance(zones, (str, bytes)) or not isinstance(zones, Sequence):
            raise InputError(f"zones must be a StimulusZone or a list of them (slab, box, ball, points), got "
                             f"{type(zones).__name__}")
        zs = list(zones)
        for i, z in enumerate(zs):
            if not isinstance(z, _core.StimulusZone):
                raise InputError(f"zones[{i}] must be a StimulusZone (slab, box, ball, points), got {type(z).__name__}")
        return zs

    def _loads(self, zs, zone_gauss):
        zg = (8 if self.dim == 1 else 4) if zone_gauss is None else v.positive_int("zone_gauss", zone_gauss)
        return _core.monodomain_zone_loads(self._rk._core, self._sys, self.cell_lo, self.cell_hi, zs, zg,
                                           self._threads)

    def run(self, params="S3", *, t_end: float, zones, dt: Optional[float] = None, dt_max: float = 0.003,
            scheme: str = "euler", stimulus_current: float = -20.0, stimulus_duration: float = 1.0,
            event_times=None, event_zones=None, probes=None, snapshot_times=(), interpolate: bool = True,
            level: float = 0.0, zone_gauss: Optional[int] = None,
            progress: Optional[Callable[[int, int], Optional[bool]]] = None,
            threads: Optional[int] = None) -> MonodomainResult:
        """Run from rest (V_R, W_R) to t_end. Without events every zone is on for 0 <= t < stimulus_duration.

        probes (P, dim): points where V^h is recorded every step. Ctrl-C returns
        myoscale.Interrupted with ``.result`` holding the last complete step.
        """
        p = _fhn(params)
        o = self._options(scheme=scheme, dt=dt, dt_max=dt_max, t_end=t_end, stimulus_current=stimulus_current,
                          stimulus_duration=stimulus_duration, event_times=event_times, event_zones=event_zones,
                          level=level, interpolate=interpolate, snapshot_times=snapshot_times, threads=threads)
        zs = self._zones(zones)
        loads = self._loads(zs, zone_gauss)
        pm = None
        if probes is not None:
            pts = v.array("probes", probes)
            if pts.ndim == 1 and self.dim == 1:
                pts = pts[:, None]
            if pts.ndim != 2 or pts.shape[1] != self.dim:
                raise InputError(f"probes must have shape (n, {self.dim}), got {pts.shape}")
            pm = _core.monodomain_probe_matrix(self._rk._core, np.ascontiguousarray(pts), self._threads)
        if progress is not None and not callable(progress):
            raise InputError(f"progress must be callable (done, total) -> bool or None, got {type(progress).__name__}")
        d = _core.monodomain_run(self._sys, p, loads, pm, o, progress)
        st = StabilityBound._from(d["stability"])
        n_rec = d["probe_v"].shape[0]
        res = MonodomainResult(
            arrival=d["arrival"], crossings=d["crossings"], probe_v=d["probe_v"], times=np.arange(n_rec) * st.dt,
            snapshot_times=np.asarray(d["snapshot_steps"], dtype=float) * st.dt, snapshots_v=d["snapshots_v"],
            stability=st, dt=st.dt, n_steps=int(d["n_steps"]), steps_done=int(d["steps_done"]),
            interrupted=bool(d["interrupted"]), cg_iterations=int(d["cg_iterations"]), v_final=d["v_final"],
            d_final=d["d_final"], w_final=d["w_final"])
        if res.interrupted:
            raise interrupted(f"monodomain run interrupted at t = {res.steps_done * st.dt:g}; .result holds the last "
                              "complete state", result=res)
        return res


def write_vtk(model: Monodomain, result: MonodomainResult, folder, name: str = "monodomain") -> dict:
    """VTK files for ParaView through :mod:`myoscale.vtk`: ``<name>_arrival.vtu`` (per node: arrival
    time, crossings, final V^h) and the snapshots as the series ``<name>.pvd`` (V^h per node at
    each snapshot time). folder: a ResultsFolder or an existing folder. Returns name -> path."""
    import os

    from .. import vtk
    from ..output import ResultsFolder

    if not isinstance(model, Monodomain):
        raise InputError(f"model must be a Monodomain, got {type(model).__name__}")
    if not isinstance(result, MonodomainResult):
        raise InputError(f"result must be a MonodomainResult (Monodomain.run), got {type(result).__name__}")
    if result.arrival.shape != (model.n_nodes,):
        raise InputError(f"result has {result.arrival.shape[0]} nodes, the model {model.n_nodes}")
    if not isinstance(name, str) or not name or os.sep in name:
        raise InputError(f"name must be a plain file-name stem, got {name!r}")
    if not isinstance(folder, ResultsFolder) and not (isinstance(folder, (str, os.PathLike)) and os.path.isdir(folder)):
        raise InputError(f"folder must be a ResultsFolder or an existing folder, got {folder!r}")
    pts = model.nodes if model.dim >= 2 else np.column_stack([model.nodes, np.zeros(model.n_nodes)])

    def write(fname, data):
        if isinstance(folder, ResultsFolder):
            return vtk.write_points(folder, pts, data, name=fname)
        return vtk.write_points(os.path.join(folder, fname), pts, data)

    out = {"arrival": write(f"{name}_arrival.vtu", {"arrival": result.arrival,
                                                    "crossings": result.crossings.astype(float),
                                                    "v_final": result.v_final})}
    if result.snapshots_v.shape[0]:
        with vtk.PvdSeries(folder, name) as series:
            for t, vs in zip(result.snapshot_times, result.snapshots_v):
                fname = series.next_name()
                write(fname, {"V": vs})
                series.add(float(t), fname)
        out["series"] = os.path.join(folder.path if isinstance(folder, ResultsFolder) else os.fspath(folder),
                                     name + ".pvd")
    return out


def _grid_cells(g: GridInfo):
    """The cells between the nodes of a grid: (prod(shape - 1), dim) lower and upper corners."""
    dim = len(g.shape)
    axes = [g.origin[i] + g.spacing[i] * np.arange(g.shape[i] - 1) for i in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij")
    lo = np.ascontiguousarray(np.stack([m.ravel() for m in mesh], axis=1))
    return lo, lo + np.asarray(g.spacing)


def _to_scipy(t) -> sp.csr_matrix:
    indptr, indices, values, shape = t
    return sp.csr_matrix((values, indices, indptr), shape=tuple(int(s) for s in shape))
