"""Motor units: fibre counts, node assignment, recruitment and rate coding.

Fibre counts (SPEC.md §4, dissertation §3.1.1 eq 3.1)::

    y_i = a exp[(ln R / d)(i - 1)],  i = 1..n,   d = n - 1 ("n-1", default: y_n = aR)
                                                  d = n     ("n", as printed: y_n = a R^((n-1)/n))

Recruitment and rate coding after Fuglevand, Winter & Patla (1993), J.
Neurophysiol. 70(6):2470-2488 (the C++ table ``"recruitment"``, named set
``"fuglevand_1993"`` = the defaults; see :func:`recruitment_parameters`)::

    RTE_i  = exp(ln(RR) i / n)                          recruitment threshold (drive units)
    r_i(E) = min(MFR + g_e (E - RTE_i), PFR_i)  for E >= RTE_i, else 0 (Hz)
    PFR_i  = PFR1 - PFRD RTE_i / RTE_n                  (about 34.7 Hz first unit, 25 Hz last)

Spike trains: a unit starts at the first drive sample at or above its
threshold; after a spike at s the next is at s + (1 + cv z)/r_i(E(s)) with
z ~ N(0, 1) clipped to [-3, 3] (Fuglevand's CV 0.2; cv = 0 is deterministic),
the drive interpolated linearly between samples. The train pauses when E
drops below threshold. The C++ kernel generates the trains
(``myoscale._core.motor_unit_spike_trains``); units draw from independent
streams seeded by (seed, unit).

The spike trains can feed the calcium model directly
(:func:`node_arrivals` maps each node to its unit's train).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _core
from . import _validate as v
from .parameters import as_struct
from .chemistry import ArrivalLists
from .errors import InputError

__all__ = [
    "MU_EXPONENT_CONVENTIONS",
    "FibreCountParameters",
    "fibre_counts",
    "assign_nodes_to_units",
    "RecruitmentParameters",
    "recruitment_parameters",
    "recruitment_thresholds",
    "peak_firing_rates",
    "firing_rates",
    "active_units",
    "SpikeTrains",
    "spike_trains",
    "node_arrivals",
]

MU_EXPONENT_CONVENTIONS = ("n-1", "n")


#: The table-bound §4 fibre-count struct (a, R; C++ declares units, ranges, the MU-1 defaults).
FibreCountParameters = _core.FibreCountParameters


def fibre_counts(
    a: Optional[float] = None, n: int = 120, R: Optional[float] = None, mu_exponent_convention: str = "n-1",
    round_to_int: bool = False, params=None,
) -> np.ndarray:
    """Fibres per motor unit y_1..y_n (SPEC.md §4); MU-1: a=10, n=120, R=100 gives y_n = 1000, sum 26090.31.

    a, R: override ``params`` (a set name, default 'mu_1' = a 10, R 100; a
    :class:`myoscale.Parameters`, a mapping or a FibreCountParameters).
    ``round_to_int`` rounds to the nearest integer (int64) -- only on request, as §4 says.
    """
    overrides = {k: val for k, val in (("a", a), ("R", R)) if val is not None}
    p = as_struct(FibreCountParameters, params, overrides, default="mu_1")
    n = v.positive_int("n", n)
    v.choice("mu_exponent_convention", mu_exponent_convention, MU_EXPONENT_CONVENTIONS)
    if not isinstance(round_to_int, (bool, np.bool_)):
        raise InputError(f"round_to_int must be True or False, got {type(round_to_int).__name__} {round_to_int!r}")
    y = _core.motor_unit_fibre_counts(params=p, n=n, convention=mu_exponent_convention)
    return np.rint(y).astype(np.int64) if round_to_int else y


def assign_nodes_to_units(n_nodes: int, counts, seed: int = 0) -> np.ndarray:
    """Unit index (0-based) of every node, deterministic for a seed.

    Each unit receives a number of nodes proportional to its fibre count
    (largest-remainder rounding, so the numbers sum to n_nodes); the nodes are
    taken from ``numpy.random.default_rng(seed).permutation(n_nodes)`` in unit
    order, so the units are spatially interleaved at random.
    """
    n_nodes = v.positive_int("n_nodes", n_nodes)
    seed = v.positive_int("seed", seed, minimum=0)
    y = v.array("counts", counts, ndim=1, min_size=1)
    if y.min() < 0 or y.sum() <= 0:
        raise InputError("counts must be non-negative with a positive sum (fibres per unit)")
    # labels, the permutation and its int64 work arrays
    v.memory(f"unit labels of {n_nodes} nodes", 32.0 * n_nodes + 24.0 * y.size)
    share = y / y.sum() * n_nodes
    per_unit = np.floor(share).astype(np.int64)
    rest = n_nodes - int(per_unit.sum())
    if rest:
        # Largest remainders first; ties go to the lower unit index (stable sort).
        order = np.argsort(-(share - per_unit), kind="stable")
        per_unit[order[:rest]] += 1
    perm = np.random.default_rng(seed).permutation(n_nodes)
    labels = np.empty(n_nodes, dtype=np.int64)
    labels[perm] = np.repeat(np.arange(y.size, dtype=np.int64), per_unit)
    return labels


#: The table-bound recruitment struct (C++ declares names, units, ranges and defaults).
RecruitmentParameters = _core.RecruitmentParameters


def recruitment_parameters(params="fuglevand_1993", **overrides) -> RecruitmentParameters:
    """Recruitment constants: a named set ('fuglevand_1993', the defaults), a
    :class:`myoscale.Parameters`, a mapping or a RecruitmentParameters, with
    keyword overrides; checked in C++ (ranges, then PFR1 - PFRD >= MFR)."""
    p = as_struct(RecruitmentParameters, params, overrides, default="fuglevand_1993")
    _core.recruitment_validate_parameters(p)
    return p


def _params(params) -> RecruitmentParameters:
    return recruitment_parameters(params)


def recruitment_thresholds(n_units: int = 120, params=None) -> np.ndarray:
    """RTE_i = exp(ln(RR) i/n), i = 1..n (drive units); n_units refused above the memory budget."""
    p = _params(params)
    return _core.recruitment_thresholds(n_units=v.positive_int("n_units", n_units),
                                        recruitment_range=p.recruitment_range)


def peak_firing_rates(n_units: int = 120, params=None) -> np.ndarray:
    """PFR_i = PFR1 - PFRD RTE_i/RTE_n [Hz]."""
    p = _params(params)
    n_units = v.positive_int("n_units", n_units)
    v.memory(f"peak firing rates of {n_units} motor units", 24.0 * n_units)
    rte = recruitment_thresholds(n_units, p)
    return p.peak_rate_first - p.peak_rate_difference * rte / rte[-1]


def firing_rates(drive, n_units: int = 120, params=None) -> np.ndarray:
    """Rates r_i(E) [Hz] for each drive value: shape (len(drive), n_units); 0 below threshold."""
    p = _params(params)
    scalar = np.ndim(drive) == 0
    d = np.atleast_1d(v.array("drive", drive))
    if d.ndim != 1:
        raise InputError(f"drive must be a scalar or 1D, got shape {d.shape}")
    r = _core.motor_unit_firing_rates(drive=d, n_units=v.positive_int("n_units", n_units), params=p)
    return r[0] if scalar else r


def active_units(drive, n_units: int = 120, params=None) -> np.ndarray:
    """Number of recruited units (E >= RTE_i) for each drive value."""
    rte = recruitment_thresholds(n_units, params)
    n = np.searchsorted(rte, v.array("drive", drive), side="right")
    return int(n[0]) if np.ndim(drive) == 0 else n


@dataclass
class SpikeTrains:
    """Per-unit spike times [s] in CSR form: unit i fires at ``times[indptr[i]:indptr[i+1]]``."""

    indptr: np.ndarray
    times: np.ndarray
    cv: float
    seed: int
    params: RecruitmentParameters

    @property
    def n_units(self) -> int:
        return int(self.indptr.size - 1)

    @property
    def counts(self) -> np.ndarray:
        """Spikes per unit."""
        return np.diff(self.indptr)

    def unit(self, i: int) -> np.ndarray:
        return self.times[self.indptr[i] : self.indptr[i + 1]]

    def as_arrivals(self) -> ArrivalLists:
        """The trains as calcium pulse lists (one 'node' per unit)."""
        return ArrivalLists(self.indptr, self.times)


def spike_trains(
    t,
    drive,
    n_units: int = 120,
    params=None,
    cv: float = 0.2,
    seed: int = 0,
) -> SpikeTrains:
    """Spike trains of every unit for a drive E(t) sampled at strictly increasing t [s].

    cv: coefficient of variation of the inter-spike interval (Fuglevand 1993:
    0.2; 0 gives deterministic trains; must be < 1/3). Deterministic for a seed.
    The trains are refused above the memory budget by an upper bound of their
    spike count (every recruited unit at its peak rate).
    """
    p = _params(params)
    t = v.increasing("t", v.array("t", t, ndim=1, min_size=2))
    d = v.array("drive", drive, ndim=1)
    if d.shape != t.shape:
        raise InputError(f"drive must have one sample per time ({t.size}), got shape {d.shape}")
    cv = v.nonnegative("cv", cv)
    if cv >= 1.0 / 3.0:
        raise InputError(f"cv must be < 1/3 (intervals stay positive with z clipped to [-3, 3]), got {cv!r}")
    seed = v.positive_int("seed", seed, minimum=0)
    if seed >= 2**64:
        raise InputError(f"seed must be < 2**64, got {seed}")
    indptr, times = _core.motor_unit_spike_trains(t=t, drive=d, n_units=v.positive_int("n_units", n_units), params=p,
                                                  cv=cv, seed=seed)
    return SpikeTrains(indptr, times, cv, seed, p)


def node_arrivals(labels, trains: SpikeTrains) -> ArrivalLists:
    """Pulse times per node: every node receives the spike train of its unit (labels from
    :func:`assign_nodes_to_units`). Vectorized gather, no loop over nodes."""
    lab = np.asarray(labels)
    if lab.dtype.kind not in "iu" or lab.ndim != 1:
        raise InputError(f"labels must be a 1D integer array, got {lab.dtype} {lab.shape}")
    if lab.size == 0:
        raise InputError("labels must not be empty")
    if lab.min() < 0 or lab.max() >= trains.n_units:
        raise InputError(
            f"labels must lie in [0, {trains.n_units - 1}] (the number of units in the trains), "
            f"got [{lab.min()}, {lab.max()}]"
        )
    counts = trains.counts[lab]
    indptr = np.zeros(lab.size + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    starts = trains.indptr[:-1][lab]
    idx = np.repeat(starts - indptr[:-1], counts) + np.arange(indptr[-1], dtype=np.int64)
    return ArrivalLists(indptr, trains.times[idx])
