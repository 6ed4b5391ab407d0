"""FitzHugh-Nagumo on branched neural trees, NMJ events at the endings, and
Monte-Carlo tree growth (SPEC.md §1.4, §2.1, §2.2; dissertation §8.1, §8.3).

The numerics are in C++ (``myoscale._core.tree_*``; equations and conventions
in ``cpp/include/myoscale/excitation/cable_tree.hpp``); this module checks
types and shapes, builds one ``_core.TreeOptions`` / ``_core.GrowthOptions``
per call and wraps the results.

* :func:`make_tree` -- a validated tree from node positions and segments
  (cycles, disconnected parts, zero-length segments, non-positive radii are
  refused, naming the node). A segment's radius r gives the per-branch area
  A_b = r**2 of the junction equation (radius 1: the SPEC default A_b = 1).
* :func:`resample` -- the solver grid at spacing dx (§1.4): each branch of
  length L gets max(1, round(L/dx)) equal intervals; junctions are shared.
* :func:`solve_tree` -- FTCS on the branches, Neumann ghosts at free ends, the
  junction current balance (eq 8.3, nodal area A = ``junction_area``), root
  stimulus Is for t < Ts (or a train: Is for Ts after each of
  ``stimulus_onsets``, §11 step 1), per-node arrival times (first downward crossing of
  0, t_{n+1} of the crossing step) and NMJ events at the endings with the
  re-arm rule of §2.1. A time step above the cable or junction bound raises
  StabilityError naming the bound.
* :func:`area_matched` -- the tree with radii such that the children's areas
  sum to the parent's at every branching (conduction through dense trees).
* :func:`grow_tree` -- §2.2 exactly, deterministic for a seed:
  ``numpy.random.default_rng(seed)`` seeds a C++ port of numpy's PCG64 stream
  (bit for bit; tests compare it with numpy and with a plain-NumPy
  implementation of §2.2 node for node).

Memory: a tree of N nodes ~64 bytes per node plus 8 bytes per served point; a
grid of M solver nodes ~72 bytes per node; a run ~80 bytes per grid node plus
8 bytes per probe per recorded step; growth ~320 bytes per target.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence

import numpy as np

from .. import _core
from .. import _validate as v
from ..errors import InputError, interrupted
from ..parameters import as_struct
from .fitzhugh_nagumo import DEFAULT_BOUND_V_RANGE, FhnParameters, _v_range

__all__ = [
    "NeuralTree",
    "TreeGrid",
    "make_tree",
    "y_tree",
    "resample",
    "served_points",
    "area_matched",
    "stability_bound",
    "solve_tree",
    "TreeResult",
    "grow_tree",
    "write_vtk",
]

#: A validated tree (bound C++ type): ``points`` (N, 3), ``parent`` (N,; -1 at
#: the root), ``radius`` (N,; of the segment into each node), ``root``,
#: ``endings`` (leaf nodes, ascending), ``served_indptr``/``served`` (CSR of the
#: target points each ending serves), ``path_length`` (N,; along the tree).
NeuralTree = _core.NeuralTree
#: The solver grid (bound C++ type): ``positions`` (M, 3), ``edges`` (E, 2),
#: ``root``, ``endings`` (grid index of each tree ending), ``tree_node``,
#: ``branches`` (dict of per-branch arrays: start, end, n_intervals, length, h, area), ``dx``.
TreeGrid = _core.TreeGrid


def _progress(progress):
    if progress is not None and not callable(progress):
        raise InputError(f"progress must be callable (done, total) -> bool or None, got {type(progress).__name__}")
    return progress


def _vec3(name: str, value) -> List[float]:
    return v.array(name, value, shape=(3,)).tolist()


def make_tree(points, segments, root: int = 0, radius=None, served: Optional[Sequence] = None) -> NeuralTree:
    """A validated tree from node positions (N, 3) and undirected segments (E, 2).

    ``radius``: one per segment (default 1; A_b = r**2 must be > 0).
    ``served``: one integer array per ending (endings = leaves other than the
    root, in ascending node order) listing the target points it serves.
    """
    P = v.array("points", points, shape=(None, 3))
    S = np.asarray(segments)
    if S.dtype.kind not in "iu" or S.ndim != 2 or S.shape[1] != 2:
        if not (S.size == 0 and S.ndim in (1, 2)):
            raise InputError(f"segments must be an (E, 2) integer array of node indices, got shape {S.shape} "
                             f"dtype {S.dtype}")
        S = np.zeros((0, 2), np.int64)
    root = v.positive_int("root", root, minimum=0)
    R = np.zeros(0) if radius is None else v.array("radius", radius, shape=(S.shape[0],))
    if served is None:
        indptr, flat = np.zeros(0, np.int64), np.zeros(0, np.int64)
    else:
        if isinstance(served, (str, bytes)) or not hasattr(served, "__len__"):
            raise InputError(f"served must be a sequence of index arrays (one per ending), got {type(served).__name__}")
        lists = []
        for k, s in enumerate(served):
            a = np.asarray(s)
            if a.size and (a.dtype.kind not in "iu" or a.ndim != 1):
                raise InputError(f"served[{k}] must be a 1D integer array, got shape {a.shape} dtype {a.dtype}")
            lists.append(a.astype(np.int64).ravel())
        indptr = np.concatenate([[0], np.cumsum([a.size for a in lists])]).astype(np.int64)
        flat = np.concatenate(lists).astype(np.int64) if lists else np.zeros(0, np.int64)
    return _core.tree_make(P, S.astype(np.int64), root, R, indptr, flat)


def y_tree(length: float = 5.0, angle: float = 45.0) -> NeuralTree:
    """The §1.4 Y-tree (TREE-1): a root branch along x and two daughters at +-angle degrees, each of ``length``."""
    L = v.positive("length", length)
    a = np.radians(v.in_range("angle", angle, 0.0, 90.0))
    if a == 0.0:
        raise InputError("angle must be > 0 degrees (the daughters would coincide)")
    pts = np.array([[0, 0, 0], [L, 0, 0], [L + L * np.cos(a), L * np.sin(a), 0], [L + L * np.cos(a), -L * np.sin(a), 0]])
    return make_tree(pts, [[0, 1], [1, 2], [1, 3]])


def resample(tree: NeuralTree, dx: float = 0.1) -> TreeGrid:
    """The solver grid of ``tree`` at spacing ``dx`` (SPEC §1.4)."""
    if not isinstance(tree, NeuralTree):
        raise InputError(f"tree must be a NeuralTree (make_tree / grow_tree), got {type(tree).__name__}")
    return _core.tree_resample(tree, v.positive("dx", dx))


def served_points(tree: NeuralTree) -> List[np.ndarray]:
    """The target indices each ending serves (one array per ending, ``tree.endings`` order)."""
    if not isinstance(tree, NeuralTree):
        raise InputError(f"tree must be a NeuralTree, got {type(tree).__name__}")
    ip = tree.served_indptr
    return np.split(tree.served, ip[1:-1]) if ip.size > 1 else []


def area_matched(tree: NeuralTree) -> NeuralTree:
    """The same tree with area-matched radii: every child segment of a node with N_c children gets
    the area A_c = A_in / N_c of the segment into that node (A_in = 1 at the root), so at every
    branch point the children's areas sum to the parent's, and the junction equation (capacitance
    junction_area x A_in) is a plain cable point. An extension of §1.4/§2.2 (which use A_b = 1): a
    tree grown densely to serve a muscle blocks conduction at its junctions with unit areas (the
    wave must excite twice the cross-section at every branching, a few tenths of a cm apart)."""
    if not isinstance(tree, NeuralTree):
        raise InputError(f"tree must be a NeuralTree (make_tree / grow_tree), got {type(tree).__name__}")
    parent = np.asarray(tree.parent)
    n, root = parent.size, int(tree.root)
    nc = np.bincount(parent[parent >= 0], minlength=n)
    a_in = np.ones(n)
    done = np.zeros(n, dtype=bool)
    done[root] = True
    p = np.where(parent >= 0, parent, root)
    while not done.all():  # one pass per tree level (vectorized over the nodes of the level)
        sel = ~done & done[p]
        a_in[sel] = a_in[p[sel]] / nc[p[sel]]
        done |= sel
    child = np.flatnonzero(parent >= 0)
    return make_tree(tree.points, np.column_stack([parent[child], child]), root, radius=np.sqrt(a_in[child]),
                     served=served_points(tree))


def _grid(grid) -> TreeGrid:
    if not isinstance(grid, TreeGrid):
        raise InputError(f"grid must be a TreeGrid (resample(tree, dx)), got {type(grid).__name__}")
    return grid


def stability_bound(grid: TreeGrid, params="S1", junction_area: float = 0.1,
                    v_range=DEFAULT_BOUND_V_RANGE) -> dict:
    """The tightest FTCS bound of the grid: ``dt``, ``cable_dt`` (2/(4 c1/h^2 + max|f'|)
    over the branches), ``junction_dt`` (2/(c1 sum_b A_b/(A h_b) + max|f'|) over the
    junctions), ``junction`` (True if the junction bound is the tighter), ``where``."""
    lo, hi = _v_range(v_range)
    return _core.tree_stability_bound(as_struct(FhnParameters, params), _grid(grid),
                                      v.positive("junction_area", junction_area), lo, hi)


@dataclass
class TreeResult:
    """Result of :func:`solve_tree`.

    ``arrival`` (M,): first downward crossing of ``arrival_level`` per grid node
    (NaN: never). ``nmj_ending``/``nmj_time``: NMJ events (index into
    ``grid.endings``, time), in time order. ``probe_t``/``probe_v``: V at the
    probe grid nodes every ``record_every`` steps. ``v_final``/``w_final``: the
    last complete state. ``n_stimuli``: pulses of the root stimulus train.
    """

    grid: TreeGrid
    dt: float
    arrival: np.ndarray
    nmj_ending: np.ndarray
    nmj_time: np.ndarray
    probe_nodes: np.ndarray
    probe_t: np.ndarray
    probe_v: np.ndarray
    v_final: np.ndarray
    w_final: np.ndarray
    n_steps: int
    steps_done: int
    stimulus_steps: int
    interrupted: bool = False
    diverged_at_step: Optional[int] = None
    n_stimuli: int = 1

    def events_at(self, ending: int) -> np.ndarray:
        """NMJ event times of one ending (index into ``grid.endings``)."""
        return self.nmj_time[self.nmj_ending == ending]

    def ending_events(self) -> List[np.ndarray]:
        """The NMJ detector output per ending: one array of event times (ascending) per ending,
        ``grid.endings`` order (what :func:`myoscale.coupling.nmj_events_to_zones` takes)."""
        n_end = len(self.grid.endings)
        order = np.argsort(self.nmj_ending, kind="stable")  # events are in time order: stable keeps it per ending
        counts = np.bincount(self.nmj_ending, minlength=n_end) if self.nmj_ending.size else np.zeros(n_end, int)
        return np.split(self.nmj_time[order], np.cumsum(counts)[:-1]) if n_end else []


def solve_tree(
    grid: TreeGrid,
    params="S1",
    *,
    dt: float = 0.004,
    t_end: float = 20.0,
    junction_area: float = 0.1,
    stimulus_current: float = -100.0,
    stimulus_duration: float = 0.5,
    stimulus_onsets=None,
    v_initial: float = 1.2,
    w_initial: float = -0.625,
    arrival_level: float = 0.0,
    interpolate: bool = False,
    nmj_threshold: float = 0.0,
    nmj_rearm: float = 0.5,
    nmj_refractory: float = 0.0,
    probe_nodes: Sequence[int] = (),
    record_every: int = 1,
    allow_unstable: bool = False,
    stability_v_range=DEFAULT_BOUND_V_RANGE,
    progress: Optional[Callable[[int, int], Optional[bool]]] = None,
) -> TreeResult:
    """FitzHugh-Nagumo on a neural tree by FTCS (SPEC §1.4; defaults are TREE-1's).

    Root stimulus ``stimulus_current`` (negative excites) added to the root's
    nodal equation for the steps n < round(stimulus_duration/dt); with
    ``stimulus_onsets`` (strictly increasing times in [0, t_end)) for the steps
    round(t_k/dt) <= n < round(t_k/dt) + round(stimulus_duration/dt) after each
    onset t_k (a train; None = one pulse at 0). ``probe_nodes``:
    grid nodes whose V(t) is recorded (e.g. ``grid.endings``). Above the
    tightest cable/junction bound (:func:`stability_bound`) StabilityError
    unless ``allow_unstable`` (then a run that turns non-finite stops and
    reports ``diverged_at_step``). ``progress(done, total)`` every 256 steps
    (False stops early); Ctrl-C raises :class:`myoscale.Interrupted` with
    ``.result`` holding the last complete state. MemoryBudgetError before a
    run larger than the budget.
    """
    g = _grid(grid)
    p = as_struct(FhnParameters, params)
    lo, hi = _v_range(stability_v_range)
    probes = np.atleast_1d(np.asarray(probe_nodes))
    if probes.size and (probes.dtype.kind not in "iu" or probes.ndim != 1 or np.any(probes < 0)
                        or np.any(probes >= len(g))):
        raise InputError(f"probe_nodes must be a 1D array of grid node indices in 0..{len(g) - 1}, "
                         f"got {probes.tolist()!r:.200}")
    probes = probes.astype(np.int64)
    onsets = [] if stimulus_onsets is None else v.array("stimulus_onsets", stimulus_onsets, ndim=1).tolist()
    v.memory(f"root stimulus train ({len(onsets)} onsets)", 16.0 * len(onsets))
    opts = _core.TreeOptions(
        dt=v.positive("dt", dt), t_end=v.nonnegative("t_end", t_end),
        junction_area=v.positive("junction_area", junction_area),
        stimulus_current=v.finite("stimulus_current", stimulus_current),
        stimulus_duration=v.nonnegative("stimulus_duration", stimulus_duration), stimulus_onsets=onsets,
        v_initial=v.finite("v_initial", v_initial), w_initial=v.finite("w_initial", w_initial),
        arrival_level=v.finite("arrival_level", arrival_level), interpolate=v.flag("interpolate", interpolate),
        nmj_threshold=v.finite("nmj_threshold", nmj_threshold), nmj_rearm=v.finite("nmj_rearm", nmj_rearm),
        nmj_refractory=v.nonnegative("nmj_refractory", nmj_refractory),
        probe_nodes=[int(q) for q in probes], record_every=v.positive_int("record_every", record_every),
        allow_unstable=v.flag("allow_unstable", allow_unstable), bound_v_lo=lo, bound_v_hi=hi)
    v.step_count(opts.t_end, opts.dt, "t_end")
    v.memory(f"FHN tree run ({len(g)} nodes, {probes.size} probes)", _core.tree_run_memory_bytes(opts, g))
    r = _core.tree_solve_fhn(p, g, opts, _progress(progress))
    div = int(r["diverged_at_step"])
    res = TreeResult(
        grid=g, dt=opts.dt, arrival=r["arrival"], nmj_ending=r["nmj_ending"], nmj_time=r["nmj_time"],
        probe_nodes=probes, probe_t=r["probe_t"], probe_v=r["probe_v"], v_final=r["v_final"],
        w_final=r["w_final"], n_steps=int(r["n_steps"]), steps_done=int(r["steps_done"]),
        stimulus_steps=int(r["stimulus_steps"]), interrupted=bool(r["interrupted"]),
        diverged_at_step=None if div < 0 else div, n_stimuli=int(r["n_stimuli"]))
    if res.interrupted:
        raise interrupted(f"FHN tree run interrupted at t = {res.steps_done * opts.dt:g} (step {res.steps_done} of "
                          f"{res.n_steps}); .result holds the last complete state", result=res)
    return res


def _rng_state(seed):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    s = np.random.default_rng(int(seed)).bit_generator.state
    return (int(s["state"]["state"]), int(s["state"]["inc"]), bool(s["has_uint32"]), int(s["uinteger"]))


def grow_tree(
    targets,
    *,
    seed: int = 0,
    root=(0.0, 0.0, 0.0),
    direction=(1.0, 0.0, 0.0),
    segment_length: float = 1.0,
    theta_max: float = 60.0,
    n_end: int = 1,
    max_retries: int = 10,
    domain=None,
) -> NeuralTree:
    """Monte-Carlo growth of a tree serving ``targets`` (n, 3) (SPEC §2.2).

    ``segment_length`` l (SPEC default 10 dx = 1.0 at dx = 0.1), ``theta_max``
    in degrees, ``n_end`` points per ending at most, ``domain`` an optional box
    ((x0, y0, z0), (x1, y1, z1)) the targets must lie in. Targets must be
    distinct and more than ``n_end``. The same seed gives the same tree
    (numpy's PCG64 stream in the §2.2 draw order). The result's endings serve
    every target exactly once (``served_points``); ``path_length`` gives the
    branch path lengths from the root.
    """
    P = v.array("targets", targets, shape=(None, 3))
    o = _core.GrowthOptions(
        root=_vec3("root", root), direction=_vec3("direction", direction),
        segment_length=v.positive("segment_length", segment_length),
        theta_max=v.in_range("theta_max", theta_max, 0.0, 180.0), n_end=v.positive_int("n_end", n_end),
        max_retries=v.positive_int("max_retries", max_retries, minimum=0))
    if domain is not None:
        try:
            lo, hi = domain
        except (TypeError, ValueError):
            raise InputError(f"domain must be a pair of corners ((x0, y0, z0), (x1, y1, z1)), got {domain!r}") from None
        o.has_domain = True
        o.domain_lo = _vec3("domain lower corner", lo)
        o.domain_hi = _vec3("domain upper corner", hi)
    v.memory(f"tree growth ({P.shape[0]} targets)", 320.0 * P.shape[0])
    tree, _stats, _state = _core.tree_grow(P, o, _rng_state(seed))
    return tree


def write_vtk(target, grid: TreeGrid, result: Optional[TreeResult] = None, *, name: Optional[str] = None) -> str:
    """The grid as VTK polylines with the arrival times (and final V) as point data
    (through :func:`myoscale.vtk.write_polylines`); returns the file's path."""
    g = _grid(grid)
    data = {}
    if result is not None:
        if not isinstance(result, TreeResult) or result.grid is not g:
            raise InputError("result must be the TreeResult of a run on this grid")
        data = {"arrival": result.arrival, "v_final": result.v_final}
    from .. import vtk  # lazily: meshio is only needed for output

    return vtk.write_polylines(target, g.positions, g.edges, point_data=data, name=name)
