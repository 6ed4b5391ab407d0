"""The hand-over between the scales of the coupled pipeline (SPEC.md §11, §2.1, §3.4): the ONE place
where time scales, units and the data passed from one stage to the next are decided.

Stages and what they exchange (plain arrays and time series; each stage can run alone from the
saved output of the previous one):

1. nerve (optional; S1 model units) -> NMJ events: :func:`nerve_events` stimulates the root of a
   resampled tree with the train t_S1 = 10 t_i (§11 step 1: Is = -100 for Ts = 0.5, FTCS, dt 0.004
   or 0.9 x the tree's bound if that is smaller) and returns each ending's §2.1 events (t_S1);
   :func:`junction_zones` maps each ending onto the junction plane (§1.5: ``y = junction_y``, the
   ending's x and z snapped to the nearest node column of the muscle; endings sharing a column share
   its zone, a ball of radius r_s); :func:`nmj_events_to_zones` turns the events into muscle
   stimulation events (t_ms = t_S1/10, the S1 -> S3 unit map of §11; lengths: 1 model unit = 1 cm).
   Standalone (§11 step 3, the PIPE-1 default): :func:`stimulus_times` t_i = k T_int, t_i < stop.
2. muscle excitation (S3: ms, cm) -> per-node pulse times: :func:`excite` runs the 3D FHN
   (RK-Galerkin, lumped mass, forward Euler, §1.5) and applies the §2.1 crossing detector
   (downward crossing of V_th, re-arm above V_re) at EVERY node, every step -- the calcium pulse
   times t_i of §11 step 4, in ms, as CSR lists (:class:`myoscale.chemistry.ArrivalLists`).
3. calcium -> activation at the output times: :func:`activation_at_outputs` integrates §3 at every
   node with its own t_i, in the calcium clock t_s = s_c t_ms (s_c = 1e-3, §3.4) with its own step
   dt_c = 0.003 ms, and samples alpha at the mechanics output times t_k = k * output_interval
   (every 0.3 ms, §11 step 6). alpha is (T, N), the array ``MechanicsModel.sequence`` takes.
4. mechanics -> force: :func:`reaction_force` is F(t) = the fibre-direction component of the
   reaction on the force plane (N; positive = the muscle pulls on its support).

Time units: excitation and mechanics ms, calcium s (via s_c), nerve S1 units (via 1/10).

Memory (N nodes, T output times, P probes): the excitation keeps a block of B <= 256 coefficient
vectors (8 B N B), V at the output times (8 B N T) and the pulse lists (8 B per event); the
calcium and alpha histories at the output times 16 B N T; a checkpoint of the excitation holds
the state (d: 8 B N, W: 8 B per quadrature point) and what was recorded so far.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Sequence

import numpy as np

from . import _core
from . import _validate as v
from .chemistry import ArrivalLists
from .errors import InputError, Interrupted, interrupted

__all__ = [
    "S1_TIME_PER_MS",
    "CALCIUM_TIME_SCALE",
    "CALCIUM_DT_MS",
    "OUTPUT_INTERVAL_MS",
    "stimulus_times",
    "s1_to_ms",
    "ms_to_s1",
    "nerve_events",
    "junction_zones",
    "nmj_events_to_zones",
    "output_times",
    "ExcitationResult",
    "excite",
    "ActivationHistory",
    "activation_at_outputs",
    "reaction_force",
    "unit_forces",
]

#: §11 unit map: t_ms = t_S1 / S1_TIME_PER_MS (S3 is S1 sped up tenfold); lengths 1 model unit = 1 cm.
S1_TIME_PER_MS = 10.0
#: s_c of §3.4: the calcium clock t_s = s_c * t_ms.
CALCIUM_TIME_SCALE = 1e-3
#: the calcium ODE's own step (ms in the excitation clock, §3.4).
CALCIUM_DT_MS = 0.003
#: mechanics output interval (ms, §11 step 6).
OUTPUT_INTERVAL_MS = 0.3

_BLOCK = 256  # excitation steps per detector block


def stimulus_times(interval: float, stop: float = 40.0, first: float = 0.0) -> np.ndarray:
    """Standalone stimulation times t_i = first + k * interval for t_i < stop (ms; §11 step 3: a
    pulse at exactly `stop` is excluded)."""
    T = v.positive("interval", interval)
    stop = v.finite("stop", stop)
    first = v.nonnegative("first", first)
    n = int(np.ceil((stop - first) / T)) if stop > first else 0
    t = first + T * np.arange(max(n, 0), dtype=float)
    return t[t < stop]


def s1_to_ms(t_s1) -> np.ndarray:
    """Nerve (S1 model units) -> muscle clock (ms): t_ms = t_S1 / 10 (§11 unit map)."""
    return v.array("t_s1", t_s1) / S1_TIME_PER_MS


def ms_to_s1(t_ms) -> np.ndarray:
    """Muscle clock (ms) -> nerve (S1 model units): t_S1 = 10 t_ms (§11 unit map)."""
    return v.array("t_ms", t_ms) * S1_TIME_PER_MS


def nerve_events(grid, stimulus_times_ms, t_end: float, *, params="S1", dt: Optional[float] = None,
                 dt_max: float = 0.004, junction_area: float = 0.1, stimulus_current: float = -100.0,
                 stimulus_duration: float = 0.5, threshold: float = 0.0, rearm_level: float = 0.5,
                 refractory: float = 0.0, progress: Optional[Callable[[int, int], Optional[bool]]] = None):
    """The nerve stage of §11 (steps 1-2): FHN on the tree ``grid`` (a resampled
    :class:`myoscale.excitation.cable_tree.TreeGrid`, S1 units) with the root stimulated at
    t_S1 = 10 t_i for every muscle-clock time t_i of ``stimulus_times_ms`` (ms), run to 10 t_end
    (t_end in ms), and the §2.1 detector at every ending (``threshold``/``rearm_level``/``refractory``
    in S1 units). dt (S1) None: min(dt_max, 0.9 x the tree's FTCS bound) -- a grown tree has short
    branches whose bound can be below §1.4's 0.004; a given dt above the bound is a StabilityError.
    Returns the :class:`~myoscale.excitation.cable_tree.TreeResult`; its ``ending_events()`` are
    what :func:`nmj_events_to_zones` takes. Memory: ~80 B per grid node (the tree run).
    """
    from .excitation import cable_tree as ct

    g = ct._grid(grid)
    t = v.array("stimulus_times_ms", stimulus_times_ms, ndim=1)
    t_s1_end = v.positive("t_end", t_end) * S1_TIME_PER_MS
    if dt is None:
        bound = ct.stability_bound(g, params, junction_area=junction_area)["dt"]
        dt = min(v.positive("dt_max", dt_max), 0.9 * bound)
    return ct.solve_tree(g, params, dt=dt, t_end=t_s1_end, junction_area=junction_area,
                         stimulus_current=stimulus_current, stimulus_duration=stimulus_duration,
                         stimulus_onsets=t * S1_TIME_PER_MS, nmj_threshold=threshold, nmj_rearm=rearm_level,
                         nmj_refractory=refractory, progress=progress)


def junction_zones(ending_positions, nodes, junction_y: float, radius: float = 0.5) -> tuple:
    """The stimulation point of each nerve ending (§1.5, §11 step 2): the ending (cm) projected onto
    the plane y = ``junction_y``, its x and z snapped to the nearest node column of ``nodes`` (N, 3)
    in the node layer nearest that plane, so endings sharing a column share one zone (a ball of
    ``radius`` r_s around (x_node, junction_y, z_node)) and the zones are at most the columns.

    Returns (zone_centers (Z, 3), ending_zone (E,) int). InputError naming the ending if its
    projection is more than r_s from every node column (the junction lies outside the muscle).
    """
    from scipy.spatial import cKDTree

    E = v.array("ending_positions", ending_positions, shape=(None, 3))
    X = v.array("nodes", nodes, shape=(None, 3), min_size=3)
    jy = v.finite("junction_y", junction_y)
    r = v.positive("radius", radius)
    ylayer = X[np.argmin(np.abs(X[:, 1] - jy)), 1]
    layer = X[X[:, 1] == ylayer][:, [0, 2]]
    dist, col = cKDTree(layer).query(E[:, [0, 2]]) if E.shape[0] else (np.zeros(0), np.zeros(0, np.int64))
    far = np.flatnonzero(dist > r)
    if far.size:
        k = int(far[0])
        raise InputError(f"nerve ending {k} at {np.round(E[k], 6).tolist()} cm maps to (x, z) = "
                         f"{np.round(E[k, [0, 2]], 6).tolist()} on the junction plane y = {jy:g} cm, "
                         f"{dist[k]:.4g} cm from the nearest node column of the muscle (> r_s = {r:g} cm): "
                         f"its junction is outside the muscle ({far.size} such endings)")
    used, ending_zone = np.unique(col, return_inverse=True)
    centers = np.column_stack([layer[used, 0], np.full(used.size, jy), layer[used, 1]])
    return centers, ending_zone.astype(np.int64).ravel()


def nmj_events_to_zones(ending_events, ending_zone) -> tuple:
    """NMJ events of the nerve endings (§2.1; one array of S1 times per ending) -> the muscle's
    (event_times_ms, event_zones), sorted by time (stable): ending e's events stimulate the zone
    ``ending_zone[e]`` at t_S1/10 ms (§11 step 2)."""
    if isinstance(ending_events, (str, bytes)) or not isinstance(ending_events, Sequence):
        raise InputError(f"ending_events must be a list with one array of event times per ending, got "
                         f"{type(ending_events).__name__}")
    zones = np.asarray(ending_zone)
    if zones.ndim != 1 or zones.size != len(ending_events) or (zones.size and zones.dtype.kind not in "iu"):
        raise InputError(f"ending_zone must be one integer zone index per ending ({len(ending_events)}), got "
                         f"{zones.dtype} shape {zones.shape}")
    if zones.size and zones.min() < 0:
        raise InputError(f"ending_zone must be >= 0, got {int(zones.min())}")
    times = [v.array(f"ending_events[{e}]", t, ndim=1) for e, t in enumerate(ending_events)]
    t = np.concatenate(times) if times else np.zeros(0)
    z = np.concatenate([np.full(a.size, zones[e], dtype=np.int64) for e, a in enumerate(times)]) if times else \
        np.zeros(0, dtype=np.int64)
    order = np.argsort(t, kind="stable")
    return s1_to_ms(t[order]) if t.size else t, z[order]


def output_times(t_end: float, interval: float = OUTPUT_INTERVAL_MS) -> np.ndarray:
    """The mechanics output times t_k = k * interval, k = 0 .. round(t_end/interval) (ms)."""
    n = v.step_count(v.positive("t_end", t_end), v.positive("interval", interval), "t_end")
    return interval * np.arange(n + 1, dtype=float)


# ------------------------------------------------------------------------------- excitation
@dataclass
class ExcitationResult:
    """Per-node pulse times (CSR, ms) of :func:`excite`, V^h at the nodes at the output times
    (T, N), V^h at the probes every step (steps_done + 1, P) and the step taken."""

    pulses: ArrivalLists
    output_times: np.ndarray
    v_outputs: np.ndarray
    probe_times: np.ndarray
    probe_v: np.ndarray
    dt: float
    dt_bound: float
    n_steps: int
    fired: np.ndarray = field(default=None)  #: per stimulation event: did a node of its zone fire after it

    @property
    def counts(self) -> np.ndarray:
        return np.diff(self.pulses.indptr)

    @property
    def arrival(self) -> np.ndarray:
        """The first pulse time per node (NaN: none)."""
        c = self.counts
        out = np.full(c.size, np.nan)
        out[c > 0] = self.pulses.times[self.pulses.indptr[:-1][c > 0]]
        return out


def _npz_writer(arrays: Dict[str, np.ndarray]) -> Callable[[str], None]:
    """A writer(tmp_path) of an .npz (for output.write_atomic / ResultsFolder.write_with)."""
    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return write


def _save_npz(path: str, arrays: Dict[str, np.ndarray]) -> None:
    """Atomically (temporary name, fsync, rename): an interrupted save never leaves a torn checkpoint."""
    from .output import write_atomic

    write_atomic(path, _npz_writer(arrays))



def _load_npz(path: str) -> Dict[str, np.ndarray]:
    """Every array of an .npz file, read into memory (the file is closed on return)."""
    with np.load(path) as f:
        return {k: np.array(f[k]) for k in f.files}

def excite(model, zones, *, t_end: float, event_times, event_zones, params="S3", dt: Optional[float] = None,
           dt_max: float = 0.003, stimulus_current: float = -20.0, stimulus_duration: float = 1.0,
           threshold: float = 0.0, rearm_level: float = 0.5, output_interval: float = OUTPUT_INTERVAL_MS,
           probes=None, checkpoint_path: Optional[str] = None, checkpoint_every: int = 2000,
           progress: Optional[Callable[[int, int], None]] = None, threads: Optional[int] = None) -> ExcitationResult:
    """Run the 3D FHN of `model` (a :class:`myoscale.excitation.monodomain.Monodomain` with the lumped
    mass) from rest to t_end (ms) with the stimulation events (time ms, zone index), and return
    every node's pulse times: the downward crossings of `threshold` by V^h(x_I), interpolated in
    time, with the §2.1 re-arm rule (`rearm_level`) -- the crossing detector of core/crossings.hpp.

    The step is the §1.5 forward-Euler step (dt=None: min(dt_max, 0.9 dt_c); a given dt above
    dt_c is a StabilityError naming the bound); each step is the C++ kernel
    (``_core.monodomain_euler_steps``) plus the stimulus dt Is M_L^-1 b_z of the zones on at t_n
    (events k_e <= n < k_e + round(Ts/dt), §1.5), so the first pulse time of each node equals
    ``Monodomain.run``'s arrival. output_interval must be a multiple of dt (V^h is sampled there).

    checkpoint_path: an .npz written atomically every `checkpoint_every` steps (rounded up to whole
    detector blocks) and read at the start if it exists, so an interrupted run resumes where it
    stopped and gives bit-identical results. Ctrl-C raises myoscale.Interrupted (between steps).
    """
    from .excitation.monodomain import Monodomain

    if not isinstance(model, Monodomain):
        raise InputError(f"model must be a Monodomain, got {type(model).__name__}")
    if model.mass_kind != "lumped":
        raise InputError("excite needs the lumped mass (the §11 forward-Euler scheme); build the Monodomain "
                         "with mass='lumped'")
    p = as_fhn(params)
    thr = v.finite("threshold", threshold)
    rearm = v.finite("rearm_level", rearm_level)
    if not rearm > thr:
        raise InputError(f"rearm_level ({rearm:g}) must be above threshold ({thr:g}) for downward crossings")
    st = model.stability(p, dt=dt, dt_max=dt_max)
    step = st.dt
    n_steps = v.step_count(v.positive("t_end", t_end), step, "t_end")
    k_out = v.step_count(v.positive("output_interval", output_interval), step, "output_interval")
    if k_out < 1 or abs(k_out * step - output_interval) > 1e-9 * output_interval:
        raise InputError(f"output_interval = {output_interval:g} ms must be a multiple of the excitation step "
                         f"dt = {step:g} ms")
    zs = model._zones(zones)
    et = v.array("event_times", event_times, ndim=1)
    ez = np.asarray(event_zones)
    if ez.ndim != 1 or ez.size != et.size or (ez.size and ez.dtype.kind not in "iu"):
        raise InputError(f"event_zones must be one integer zone index per event ({et.size}), got {ez.dtype} "
                         f"shape {ez.shape}")
    if ez.size and (ez.min() < 0 or ez.max() >= len(zs)):
        raise InputError(f"event_zones must lie in [0, {len(zs) - 1}] ({len(zs)} zones), got {ez.tolist()}")
    if et.size:
        v.increasing("event_times", et, strict=False)
    n = model.n_nodes
    T_out = n_steps // k_out + 1
    v.memory(f"excitation records of {n} nodes ({T_out} output times, a block of {_BLOCK} steps)",
             8.0 * n * (T_out + _BLOCK + 4 + len(zs)))
    loads = model.zone_loads(zs).tocsr()
    inc_zone = [dt_inc for dt_inc in (step * v.finite("stimulus_current", stimulus_current)
                                      * loads.getrow(z).toarray().ravel() / model.lumped_mass
                                      for z in range(len(zs)))]
    Ks = v.step_count(v.nonnegative("stimulus_duration", stimulus_duration), step, "stimulus_duration")
    starts = np.array([v.step_count(float(t), step, "event_times") for t in et], dtype=np.int64)
    psi = model.shape_at_nodes()
    pm = None
    if probes is not None:
        pts = v.array("probes", probes, shape=(None, model.dim))
        pm = _probe_matrix(model, pts)
    threads_ = v.threads("threads", threads)
    sysm = model._sys
    from .excitation.fitzhugh_nagumo import rest_state

    vr, wr = rest_state(p)
    ev_node = np.zeros(0, dtype=np.int64)
    ev_time = np.zeros(0)
    armed = np.ones(n, dtype=bool)
    start_step = 0
    d = np.full(n, vr)
    w = np.full(model.n_quadrature, wr)
    v_prev = psi @ d
    v_out = np.zeros((T_out, n))
    v_out[0] = v_prev
    probe_hist = [] if pm is None else [(pm @ d)[None, :]]
    if checkpoint_path is not None and os.path.isfile(checkpoint_path):
        with np.load(checkpoint_path, allow_pickle=False) as c:
            if int(c["n_nodes"]) != n or float(c["dt"]) != step or int(c["n_steps"]) != n_steps:
                raise InputError(f"{checkpoint_path}: an excitation checkpoint of another model or step")
            start_step, d, w = int(c["step"]), np.array(c["d"]), np.array(c["w"])
            armed, v_prev, v_out = np.array(c["armed"]), np.array(c["v_prev"]), np.array(c["v_out"])
            ev_node, ev_time = np.array(c["ev_node"]), np.array(c["ev_time"])
            if pm is not None:
                probe_hist = [np.array(c["probe_v"])]
    every = max(_BLOCK, int(np.ceil(v.positive_int("checkpoint_every", checkpoint_every) / _BLOCK)) * _BLOCK)
    block = np.empty((_BLOCK, n))
    s = start_step
    fake = np.array([thr + 1.0, thr - 1.0])
    try:
        while s < n_steps:
            b = min(_BLOCK, n_steps - s)
            for j in range(b):
                k = s + j
                d, w = _core.monodomain_euler_steps(sysm, p, step, 1, d, w, threads_)
                on = (starts <= k) & (k < starts + Ks)
                for z in np.unique(ez[on]):
                    d += inc_zone[z]
                block[j] = d
            vb = (psi @ block[:b].T).T  # V^h at the nodes, (b, N)
            if not np.all(np.isfinite(vb)):
                j, i = np.argwhere(~np.isfinite(vb))[0]
                raise _nonfinite(s + j + 1, step, i, model, st.dt_bound)
            # the detector over [fake above, fake below, V(t_s), block]: disarmed nodes see one fake event first
            pre = np.where(armed[None, :], v_prev[None, :], fake[:, None])
            y = np.vstack([pre, v_prev[None, :], vb])
            t0 = s * step
            sc = np.concatenate([[t0 - 2 * step, t0 - step], step * np.arange(s, s + b + 1, dtype=float)])
            from .signals import _detect

            ip, vals = _detect(sc, y, thr, "down", True, rearm, 0.0, None)
            counts = np.diff(ip)
            node_of = np.repeat(np.arange(n), counts)
            real = vals >= t0  # drop the fake events of the disarmed nodes
            ev_node = np.concatenate([ev_node, node_of[real]])
            ev_time = np.concatenate([ev_time, vals[real]])
            # armed at the block end (§2.1): no event, or back above rearm after the node's last event
            has = np.zeros(n, dtype=bool)
            has[node_of[real]] = True
            last = np.full(n, -np.inf)
            np.maximum.at(last, node_of[real], vals[real])
            above = vb > rearm
            k_last = np.searchsorted(sc[3:], last[has], side="left")
            back = np.zeros(n, dtype=bool)
            if has.any():
                idx = np.flatnonzero(has)
                # any sample at or after the event sample above rearm (the event sample itself is <= threshold)
                cum = np.flip(np.logical_or.accumulate(np.flip(above, axis=0), axis=0), axis=0)
                kk = np.minimum(k_last, b - 1)
                back[idx] = cum[kk, idx] & (k_last < b)
            armed = np.where(has, back, armed | above.any(axis=0))
            for j in range(b):
                k = s + j + 1
                if k % k_out == 0:
                    v_out[k // k_out] = vb[j]
            if pm is not None:
                probe_hist.append((pm @ block[:b].T).T)
            v_prev = vb[b - 1].copy()
            s += b
            if checkpoint_path is not None and s < n_steps and s % every == 0:
                _save_npz(checkpoint_path, dict(
                    n_nodes=n, dt=step, n_steps=n_steps, step=s, d=d, w=w, armed=armed, v_prev=v_prev, v_out=v_out,
                    ev_node=ev_node, ev_time=ev_time,
                    probe_v=np.vstack(probe_hist) if pm is not None else np.zeros((0, 0))))
            if progress is not None:  # after the checkpoint: a progress that stops the run finds it saved
                progress(s, n_steps)
    except KeyboardInterrupt as exc:  # Ctrl-C in C++ (Interrupted) or between the steps (Python's)
        if isinstance(exc, Interrupted):
            raise
        raise interrupted(f"excitation interrupted at t = {s * step:g} ms (the last checkpoint, if any, holds a "
                          "complete state)") from None
    order = np.lexsort((ev_time, ev_node))
    indptr = np.zeros(n + 1, dtype=np.int64)
    indptr[1:] = np.cumsum(np.bincount(ev_node, minlength=n))
    pulses = ArrivalLists(indptr, ev_time[order])
    probe_v = np.vstack(probe_hist) if pm is not None else np.zeros((n_steps + 1, 0))
    fired = _fired(model, zs, et, ez, ev_node, ev_time, Ks * step)
    return ExcitationResult(pulses=pulses, output_times=k_out * step * np.arange(T_out), v_outputs=v_out,
                            probe_times=step * np.arange(probe_v.shape[0]), probe_v=probe_v, dt=step,
                            dt_bound=st.dt_bound, n_steps=n_steps, fired=fired)


def _fired(model, zs, et, ez, ev_node, ev_time, duration) -> np.ndarray:
    """Per stimulation event: did a node of its zone pulse between the event's stimulation and the
    zone's next one? Events of one zone within one stimulus duration of the first of a run overlap
    (the zone is on once: the NMJ events of the endings sharing a zone after one root stimulus) and
    form one stimulation [t_first, the next event at or after t_first + duration). One pass per zone
    used (zones are at most the node columns of the junction plane), not per event."""
    fired = np.zeros(et.size, dtype=bool)
    for z in np.unique(ez):
        sel = np.flatnonzero(ez == z)  # this zone's events, in time order
        members = np.isin(ev_node, _zone_members(model, zs[int(z)]))
        pulses = np.sort(ev_time[members])
        t = et[sel]
        first = np.empty_like(t)
        run = -np.inf
        for i, ti in enumerate(t.tolist()):  # events of one zone (stimuli x endings sharing it), not nodes
            if i == 0 or ti >= run + duration and ti > run:
                run = ti
            first[i] = run
        t1 = np.append(t, np.inf)[np.searchsorted(t, first + duration, side="left" if duration > 0 else "right")]
        fired[sel] = np.searchsorted(pulses, t1, side="left") > np.searchsorted(pulses, first, side="left")
    return fired


def as_fhn(params):
    from .parameters import as_struct

    return as_struct(_core.FhnParameters, params)


def _probe_matrix(model, pts):
    import scipy.sparse as sp

    indptr, indices, values, shape = _core.monodomain_probe_matrix(model._rk._core, np.ascontiguousarray(pts),
                                                                   model._threads).to_tuple()
    return sp.csr_matrix((values, indices, indptr), shape=tuple(int(x) for x in shape))


def _zone_members(model, zone) -> np.ndarray:
    x = model.nodes if model.dim > 1 else model.nodes.reshape(-1, 1)
    if zone.shape == "ball" or str(zone.shape).endswith("Ball"):
        c = np.asarray(zone.center)
        return np.flatnonzero(np.linalg.norm(x - c, axis=1) <= zone.radius)
    lo, hi = np.asarray(zone.lo), np.asarray(zone.hi)
    return np.flatnonzero(np.all((x >= lo) & (x <= hi), axis=1))


def _nonfinite(step_index, dt, node, model, bound):
    from .errors import NumericalError

    x = model.nodes[node]
    return NumericalError(f"excitation: V turned non-finite at step {step_index} (t = {step_index * dt:g} ms), node "
                          f"{node} at {np.round(x, 6).tolist()} (overflow: check dt against the bound {bound:g})")


# ------------------------------------------------------------------------------- calcium
@dataclass
class ActivationHistory:
    """[Ca] (umol/mg) and alpha at the output times (T, N), in the excitation clock (ms)."""

    times: np.ndarray
    calcium: np.ndarray
    alpha: np.ndarray
    time_scale: float
    dt: float


def activation_at_outputs(pulses: ArrivalLists, t_end: float, *, output_interval: float = OUTPUT_INTERVAL_MS,
                          dt: float = CALCIUM_DT_MS, time_scale: float = CALCIUM_TIME_SCALE, params="pipeline",
                          threads: Optional[int] = None) -> ActivationHistory:
    """§3 at every node with its own pulse times (ms), §3.4 clock and step, sampled every output_interval.

    output_interval must be a multiple of dt. Nodes without a pulse keep [Ca]0 (pure uptake).
    """
    from .studies.calcium import pipeline_calcium

    if not isinstance(pulses, ArrivalLists):
        raise InputError(f"pulses must be an ArrivalLists (ExcitationResult.pulses), got {type(pulses).__name__}")
    dt = v.positive("dt", dt)
    every = v.step_count(v.positive("output_interval", output_interval), dt, "output_interval")
    if every < 1 or abs(every * dt - output_interval) > 1e-9 * output_interval:
        raise InputError(f"output_interval = {output_interval:g} ms must be a multiple of the calcium step "
                         f"dt = {dt:g} ms")
    T = v.step_count(v.positive("t_end", t_end), output_interval, "t_end") + 1
    v.memory(f"calcium and alpha of {pulses.n_nodes} nodes at {T} output times", 16.0 * pulses.n_nodes * T)
    res = pipeline_calcium(pulses, t_end_ms=t_end, dt_ms=dt, calcium_time_scale=time_scale, params=params,
                           record_every=every, allow_empty=True, threads=threads)
    ca = np.ascontiguousarray(res.calcium[:T])
    return ActivationHistory(times=res.times_excitation[:T], calcium=ca, alpha=res.alpha[:T],
                             time_scale=float(time_scale), dt=dt)


# ------------------------------------------------------------------------------- mechanics
def reaction_force(reactions: np.ndarray, axis: int = 1, sign: float = 1.0) -> np.ndarray:
    """F(t) (N) from a condition's reactions (T, 3): the fibre-axis component times `sign`."""
    r = v.array("reactions", reactions, shape=(None, 3))
    if axis not in (0, 1, 2):
        raise InputError(f"axis must be 0, 1 or 2, got {axis!r}")
    return float(sign) * r[:, axis]


def unit_forces(force, alpha, labels, weights, n_units: Optional[int] = None) -> np.ndarray:
    """Each motor unit's share of the reaction force (T, U), from ONE mechanics solve per output time
    with all units' activation:

        F_u(t) = F(t) A_u(t) / A(t),   A_u(t) = sum_{I in u} w_I alpha_I(t),   A = sum_u A_u,

    with F_u = 0 where A(t) = 0 (no unit active), so sum_u F_u = F wherever a unit is active.
    Physically: a unit's share of the active fibre stress integrated over its territory (the active
    Blemker stress is sigma_max alpha f_L(lambda) along the fibres; in parallel fibres between the
    fixed planes, at a common stretch, the force is that integral). The passive part and the
    stretch dependence are attributed in the same proportions; it is not the force the unit would
    make alone (which needs a solve per unit; on examples/pipeline_motor_units_small.toml a unit alone
    makes 0.71-1.05 of its share and the units alone sum to 0.88-0.90 of F, ``python -m bench
    pipeline_motor_units``). force (T,), alpha (T, N), labels (N,) unit per node,
    weights (N,) nodal volumes (cm^3). Memory: 8 B T U plus the sparse unit map (N entries).
    """
    import scipy.sparse as sp

    F = v.array("force", force, ndim=1)
    a = v.array("alpha", alpha, shape=(F.size, None))
    lab = np.asarray(labels)
    if lab.ndim != 1 or lab.size != a.shape[1] or lab.dtype.kind not in "iu":
        raise InputError(f"labels must be one integer unit index per node ({a.shape[1]}), got {lab.dtype} "
                         f"shape {lab.shape}")
    w = v.array("weights", weights, shape=(a.shape[1],))
    if a.shape[1] and (lab.min() < 0 or w.min() < 0):
        raise InputError("labels and weights must be >= 0")
    U = int(lab.max()) + 1 if n_units is None else v.positive_int("n_units", n_units)
    if lab.size and lab.max() >= U:
        raise InputError(f"labels must lie in [0, {U - 1}] (n_units = {U}), got max {int(lab.max())}")
    v.memory(f"unit forces of {U} units at {F.size} output times", 16.0 * F.size * U)
    onehot = sp.csr_matrix((w, (np.arange(lab.size), lab)), shape=(lab.size, U))
    A_u = np.asarray(onehot.T @ a.T).T
    A = A_u.sum(axis=1)
    out = np.zeros_like(A_u)
    on = A > 0
    out[on] = F[on, None] * A_u[on] / A[on, None]
    return out
