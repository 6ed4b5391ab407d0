"""Hyperelastic material library (SPEC.md §6.1–6.4).

One interface for every law: given the deformation gradient F, the reference
fibre direction N and the activation α, return the first Piola stress P, the
tangent A = dP/dF, S, the Cauchy stress σ and the energy W. The formulas and
the loops over points are in C++ (``myoscale._core``); this module validates
arguments, exposes the registry of laws and named parameter sets, and wraps
results in :class:`MaterialResponse`.

Units: stresses and moduli in N/cm² (SPEC.md §0). The Guccione set, given in
kPa by the literature, is stored converted (1 kPa = 0.1 N/cm²).

Laws (``list_laws()``): ``reduced_polynomial`` (Yeoh; tendon and connective
tissue), ``mooney_rivlin``, ``muscle_matrix`` (quadratic passive muscle),
``blemker_muscle`` (matrix + Blemker fibre term, active), ``asymmetric_ct``
(eq 6.8) and ``guccione`` (§6.3(f)). Named sets (``named_sets()``): ``tendon``,
``ct_soft``, ``ct_medium``, ``ct_stiff``, ``ct_eq67``, ``rubber_5_3``,
``mooney_rivlin_beam``, ``muscle_matrix_table3_1``, ``muscle_matrix_table6_2``,
``muscle_matrix_sec6_3``, ``blemker_muscle``, ``blemker_muscle_table6_2``,
``asymmetric_ct``, ``guccione``.

Tangent layout: ``A[p, i, J, k, L] = dP_iJ/dF_kL`` (full indices); the
9x9 form used by assembly is ``A9[p, 3*i + J, 3*k + L]``.

Errors: :class:`myoscale.InputError` for bad arguments (unknown/missing/
out-of-range parameters, non-finite F, zero-length fibres, α outside [0, 1]);
:class:`myoscale.InvertedConfigurationError` for det F <= 0, so a Newton loop
can catch it and cut its step.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from .. import _core
from .. import _validate as v
from ..errors import InputError

__all__ = [
    "LawInfo",
    "Material",
    "MaterialAssignment",
    "MaterialResponse",
    "NamedSet",
    "ParameterSpec",
    "law_info",
    "list_laws",
    "list_named_sets",
    "make_material",
    "named_sets",
]


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter of a law (unit, default, valid range, source)."""

    name: str
    unit: str
    description: str
    source: str
    default: Optional[float]  # None: required
    lower: Optional[float]  # None: unbounded
    upper: Optional[float]
    lower_inclusive: bool
    upper_inclusive: bool
    range: str  # e.g. "(0, inf)"

    @property
    def required(self) -> bool:
        return self.default is None


@dataclass(frozen=True)
class LawInfo:
    """A law of the registry and its parameters."""

    name: str
    description: str
    source: str
    uses_fibre: bool
    uses_activation: bool
    parameters: Tuple[ParameterSpec, ...]

    def parameter(self, name: str) -> ParameterSpec:
        for p in self.parameters:
            if p.name == name:
                return p
        raise InputError(f"law {self.name!r} has no parameter {name!r}; its parameters: {self.parameter_names}")

    @property
    def parameter_names(self) -> Tuple[str, ...]:
        return tuple(p.name for p in self.parameters)


@dataclass(frozen=True)
class NamedSet:
    """A named parameter set of SPEC.md §6.3 (values in the law's units)."""

    name: str
    law: str
    description: str
    source: str
    values: Dict[str, float] = field(default_factory=dict)


def _laws() -> Dict[str, LawInfo]:
    out = {}
    for d in _core.material_laws():
        params = tuple(ParameterSpec(**p) for p in d["parameters"])
        out[d["name"]] = LawInfo(d["name"], d["description"], d["source"], d["uses_fibre"], d["uses_activation"], params)
    return out


_LAWS: Dict[str, LawInfo] = _laws()
_SETS: Dict[str, NamedSet] = {d["name"]: NamedSet(**d) for d in _core.material_named_sets()}


def list_laws() -> List[str]:
    """Names of all laws, in registry order."""
    return list(_LAWS)


def list_named_sets() -> List[str]:
    """Names of all named parameter sets of SPEC.md §6.3."""
    return list(_SETS)


def law_info(name: str) -> LawInfo:
    """The declaration of one law: description, source and parameters."""
    try:
        return _LAWS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown material law {name!r}; known laws: {', '.join(_LAWS)}") from None


def named_sets() -> Dict[str, NamedSet]:
    """All named parameter sets (a copy)."""
    return dict(_SETS)


def _parameter_values(name: str, parameters: Optional[Mapping[str, float]]) -> Dict[str, float]:
    if parameters is None:
        return {}
    if not isinstance(parameters, Mapping):
        raise InputError(f"parameters of {name!r} must be a mapping name -> value, got {type(parameters).__name__}")
    out = {}
    for k, val in parameters.items():
        if not isinstance(k, str):
            raise InputError(f"parameter names must be strings, got {k!r}")
        out[k] = v.finite(f"parameter {k} of {name!r}", val)
    return out


def make_material(name: str, parameters: Optional[Mapping[str, float]] = None) -> "Material":
    """Build a material from a law name or a named set.

    * law name (``"reduced_polynomial"``, ...): ``parameters`` gives the values;
      parameters with a declared default may be left out, required ones not.
    * named set (``"ct_medium"``, ...): ``parameters`` optionally overrides values.
      A name that is both a law and a set (``blemker_muscle``, ``asymmetric_ct``,
      ``guccione``) means the set: its SPEC values, overridden by ``parameters``.

    Unknown, missing and out-of-range parameters raise :class:`InputError`
    naming the parameter, its unit and range (checks made in C++, so the same
    rules hold for C++ callers).
    """
    if not isinstance(name, str):
        raise InputError(f"material name must be a string, got {type(name).__name__} {name!r}")
    values = _parameter_values(name, parameters)
    if name in _SETS:
        return Material(_core.make_named_material(name, values), name)
    if name in _LAWS:
        return Material(_core.make_material(name, values), name)
    raise InputError(
        f"unknown material {name!r}: neither a law ({', '.join(_LAWS)}) nor a named set ({', '.join(_SETS)})"
    )


# --------------------------------------------------------------------------- evaluation


@dataclass
class MaterialResponse:
    """Result of an evaluation at n points (or at one point, without the leading axis).

    ``P``, ``S``, ``sigma``: (n, 3, 3); ``W``: (n,); ``A``: (n, 3, 3, 3, 3) with
    ``A[p, i, J, k, L] = dP_iJ/dF_kL``. ``A`` is None if the tangent was not
    asked for; ``S``, ``sigma``, ``W`` are None with ``extras=False``.
    """

    P: np.ndarray
    S: Optional[np.ndarray]
    sigma: Optional[np.ndarray]
    W: Optional[np.ndarray]
    A: Optional[np.ndarray]

    @property
    def A9(self) -> Optional[np.ndarray]:
        """The tangent as (n, 9, 9): row 3i + J, column 3k + L (a view)."""
        if self.A is None:
            return None
        return self.A.reshape(self.A.shape[:-4] + (9, 9))


def _points(F, fibres, activation):
    """Validated (n, 3, 3) F, (n, 3) fibres or None, (n,) activation or None, and whether F was one point."""
    F = v.array("F", F)
    single = F.shape == (3, 3)
    if single:
        F = F[None]
    if F.ndim != 3 or F.shape[1:] != (3, 3):
        raise InputError(f"F must have shape (3, 3) or (n, 3, 3), got {F.shape}")
    n = F.shape[0]
    N = None
    if fibres is not None:
        N = v.array("fibres", fibres)
        if N.shape == (3,):
            N = np.ascontiguousarray(np.broadcast_to(N, (n, 3)))
        if N.shape != (n, 3):
            raise InputError(f"fibres must have shape (3,) or ({n}, 3), got {N.shape}")
    a = None
    if activation is not None:
        if np.ndim(activation) == 0:  # one activation for all points
            a = np.full(n, v.finite("activation", activation))
        else:
            a = v.array("activation", activation)
        if a.shape != (n,):
            raise InputError(f"activation must be a scalar or have shape ({n},), got {a.shape}")
        bad = np.flatnonzero((a < 0.0) | (a > 1.0))
        if bad.size:
            raise InputError(f"activation alpha must lie in [0, 1]; entry {int(bad[0])} is {a[bad[0]]}")
    return F, N, a, single


def _response(d: dict, single: bool) -> MaterialResponse:
    A = d["A"]
    if A is not None:
        A = A.reshape(A.shape[0], 3, 3, 3, 3)
    r = MaterialResponse(d["P"], d["S"], d["sigma"], d["W"], A)
    if single:
        first = [None if x is None else x[0] for x in (r.P, r.S, r.sigma, r.W, r.A)]
        r = MaterialResponse(*first)
    return r


class Material:
    """A hyperelastic law with fixed parameters; build with :func:`make_material`."""

    def __init__(self, core: "_core.Material", name: Optional[str] = None):
        self._core = core
        self.name = name or core.law

    @property
    def law(self) -> str:
        """Registry name of the law."""
        return self._core.law

    @property
    def parameters(self) -> Dict[str, float]:
        """The parameter values (registry names, units of :func:`law_info`)."""
        return dict(self._core.parameters)

    @property
    def info(self) -> LawInfo:
        return _LAWS[self.law]

    @property
    def uses_fibre(self) -> bool:
        return self._core.uses_fibre

    @property
    def uses_activation(self) -> bool:
        return self._core.uses_activation

    @property
    def shear_modulus(self) -> float:
        """Small-strain shear modulus μ in N/cm² (largest one for anisotropic laws)."""
        return self._core.shear_modulus

    @property
    def bulk_modulus(self) -> float:
        """Small-strain bulk modulus K in N/cm²."""
        return self._core.bulk_modulus

    def evaluate(self, F, fibres=None, activation=None, tangent: bool = True,
                 threads: Optional[int] = None, extras: bool = True) -> MaterialResponse:
        """P, (if ``tangent``) A and (if ``extras``) S, σ, W at each point.

        ``F``: (3, 3) or (n, 3, 3); ``fibres``: (3,) or (n, 3) reference fibre
        directions (normalised; required for laws with ``uses_fibre``);
        ``activation``: scalar or (n,) in [0, 1] (default 0); ``threads``:
        OpenMP threads (default: all); ``extras=False`` returns only P and A,
        what an assembly loop needs.
        """
        F, N, a, single = _points(F, fibres, activation)
        if self.uses_fibre and N is None:
            raise InputError(f"law {self.law!r} needs fibre directions: pass fibres of shape (3,) or (n, 3)")
        return _response(self._core.evaluate(F, N, a, bool(tangent), _threads(threads), bool(extras)), single)

    def stress(self, F, fibres=None, activation=None) -> np.ndarray:
        """First Piola stress P only."""
        return self.evaluate(F, fibres, activation, tangent=False, extras=False).P

    def __repr__(self) -> str:
        vals = ", ".join(f"{k}={val:g}" for k, val in self.parameters.items())
        return f"Material({self.name!r}, law={self.law!r}, {vals})"


MaterialLike = Union[Material, str, Tuple[str, Mapping[str, float]]]


def _as_material(spec: MaterialLike) -> Material:
    if isinstance(spec, Material):
        return spec
    if isinstance(spec, str):
        return make_material(spec)
    if isinstance(spec, tuple) and len(spec) == 2:
        return make_material(spec[0], spec[1])
    raise InputError(
        f"a material must be a Material, a law/set name, or a (name, parameters) pair; got {type(spec).__name__}"
    )


class MaterialAssignment:
    """Materials per node through labels: ``{label: material}``.

    Each value is a :class:`Material`, a law or named-set name, or a
    ``(name, parameters)`` pair. :meth:`evaluate` evaluates each point with the
    law of its label, in one C++ loop.
    """

    def __init__(self, materials: Optional[Mapping[int, MaterialLike]] = None):
        self._core = _core.MaterialAssignment()
        self._materials: Dict[int, Material] = {}
        for label, spec in (materials or {}).items():
            self.assign(label, spec)

    def assign(self, label: int, material: MaterialLike) -> None:
        label = _label(label)
        m = _as_material(material)
        self._core.assign(label, m._core)
        self._materials[label] = m

    @property
    def labels(self) -> List[int]:
        return sorted(self._materials)

    def __getitem__(self, label: int) -> Material:
        label = _label(label)
        if label not in self._materials:
            raise InputError(f"no material assigned to label {label} (assigned labels: {self.labels})")
        return self._materials[label]

    @property
    def max_shear_modulus(self) -> float:
        return self._core.max_shear_modulus

    @property
    def max_bulk_modulus(self) -> float:
        return self._core.max_bulk_modulus

    def evaluate(self, labels, F, fibres=None, activation=None, tangent: bool = True,
                 threads: Optional[int] = None, extras: bool = True) -> MaterialResponse:
        """Evaluate n points, each with the law of ``labels[p]`` (labels: (n,) integers)."""
        F, N, a, single = _points(F, fibres, activation)
        lab = np.asarray(labels)
        if single and lab.ndim == 0:
            lab = lab[None]
        if lab.dtype.kind not in "iu":
            raise InputError(f"labels must be integers, got dtype {lab.dtype}")
        if lab.shape != (F.shape[0],):
            raise InputError(f"labels must have shape ({F.shape[0]},), got {lab.shape}")
        lab = np.ascontiguousarray(lab, dtype=np.int64)
        unknown = np.setdiff1d(np.unique(lab), np.array(self.labels, dtype=np.int64))
        if unknown.size:
            raise InputError(f"no material assigned to label {int(unknown[0])} (assigned labels: {self.labels})")
        if N is None:
            needs = [lb for lb in np.unique(lab).tolist() if self._materials[lb].uses_fibre]
            if needs:
                raise InputError(f"label {needs[0]} uses law {self._materials[needs[0]].law!r}, which needs fibres")
        return _response(self._core.evaluate(lab, F, N, a, bool(tangent), _threads(threads), bool(extras)), single)


def _label(label) -> int:
    if isinstance(label, bool) or not isinstance(label, (int, np.integer)):
        raise InputError(f"labels must be integers, got {type(label).__name__} {label!r}")
    return int(label)


def _threads(threads: Optional[int]) -> int:
    return 0 if threads is None else v.positive_int("threads", threads)
