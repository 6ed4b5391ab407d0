"""Hyperelastic material library (SPEC.md §6.1–6.4).

One interface for every law: given the deformation gradient F, the reference
fibre direction N and the activation α, return the first Piola stress P, the
tangent A = dP/dF, S, the Cauchy stress σ and the energy W. The formulas and
the loops over points are in C++ (``myoscale._core``); this module validates
arguments, exposes the registry of laws and named parameter sets, and wraps
results in :class:`MaterialResponse`.

Units: stresses and moduli in N/cm² (SPEC.md §0). The Guccione set, given in
kPa by the literature, is stored converted (1 kPa = 0.1 N/cm²).

Laws (``list_laws()``) and named sets (``list_named_sets()``) come from the C++
registry: ``reduced_polynomial`` (Yeoh; tendon and connective tissue),
``mooney_rivlin``, ``muscle_matrix`` (quadratic passive muscle),
``blemker_muscle`` (matrix + Blemker fibre term, active), ``asymmetric_ct``
(eq 6.8), ``guccione`` (§6.3(f)) and ``neo_hookean`` (a plain compressible
test material). Each law's parameters are one C++ table (unit, default or
required, range, source): ``myoscale.Parameters("blemker_muscle",
set="blemker_muscle_table6_2", sigma_max=20)`` reads and checks them, and
``make_material`` accepts such an object.

Tangent layout: ``A[p, i, J, k, L] = dP_iJ/dF_kL`` (full indices); the
9x9 form used by assembly is ``A9[p, 3*i + J, 3*k + L]``.

Errors: :class:`myoscale.InputError` for bad arguments (unknown/missing/
out-of-range parameters, non-finite F, zero-length fibres, α outside [0, 1]);
:class:`myoscale.InvertedConfigurationError` for det F <= 0, so a Newton loop
can catch it and cut its step; :class:`myoscale.NumericalError` when the
response overflows (e.g. |F| ~ 1e120), naming the point. Types and shapes are
checked here, ranges once in C++.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from .. import _core
from .. import _validate as v
from ..errors import InputError
from ..parameters import ParameterInfo, Parameters, parameter_info

__all__ = [
    "LawInfo",
    "Material",
    "MaterialAssignment",
    "MaterialResponse",
    "NamedSet",
    "law_info",
    "list_laws",
    "list_named_sets",
    "make_material",
    "named_sets",
]

ParameterSpec = ParameterInfo  # a row of a law's table (myoscale.parameters); old name


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class LawInfo:
    """A law of the registry and the rows of its parameter table (read from C++)."""

    name: str
    description: str
    source: str
    uses_fibre: bool
    uses_activation: bool
    parameters: Tuple[ParameterInfo, ...]

    def parameter(self, name: str) -> ParameterInfo:
        for p in self.parameters:
            if p.name == name:
                return p
        raise InputError(f"law {self.name!r} has no parameter {name!r}; its parameters: {self.parameter_names}")

    @property
    def parameter_names(self) -> Tuple[str, ...]:
        return tuple(p.name for p in self.parameters)


@dataclass(frozen=True)
class NamedSet:
    """A named parameter set of SPEC.md §6.3: its complete values (defaults filled in)."""

    name: str
    law: str
    description: str
    source: str
    values: Dict[str, float] = field(default_factory=dict)


def _laws() -> Dict[str, LawInfo]:
    out = {}
    for d in _core.material_laws():
        t = _core.parameter_table(d["name"])
        out[d["name"]] = LawInfo(d["name"], t["description"], t["source"], d["uses_fibre"], d["uses_activation"],
                                 parameter_info(d["name"]))
    return out


def _sets() -> Dict[str, NamedSet]:
    out = {}
    for law in _LAWS:
        for s in _core.parameter_table(law)["sets"]:
            values = Parameters(law, set=s["name"]).as_dict()
            out[s["name"]] = NamedSet(s["name"], law, s["description"], s["source"], values)
    return out


_LAWS: Dict[str, LawInfo] = _laws()
_SETS: Dict[str, NamedSet] = _sets()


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


def make_material(name, parameters: Optional[Mapping[str, float]] = None, **overrides) -> "Material":
    """Build a material from a law name, a named set or a :class:`myoscale.Parameters`.

    * law name (``"reduced_polynomial"``, ...): ``parameters`` (a mapping, e.g. a
      ``myoscale.Parameters``) and ``**overrides`` give the values; parameters
      with a declared default may be left out, required ones not.
    * named set (``"ct_medium"``, ...): ``parameters``/``**overrides`` optionally
      override values. A name that is both a law and a set (``blemker_muscle``,
      ``asymmetric_ct``, ``guccione``, ``neo_hookean``) means the set.
    * ``myoscale.Parameters("<law>", ...)``: that law with those values.

    Unknown, missing and out-of-range parameters raise :class:`InputError`
    naming the parameter, its unit and range (checked in C++, so the same
    rules hold for C++ callers).
    """
    if isinstance(name, Parameters):
        if parameters is not None:
            raise InputError("make_material(Parameters(...)) takes no separate parameters mapping; "
                             "use Parameters.replace() or keyword overrides")
        name, parameters = name.model, name.as_dict()
    if not isinstance(name, str):
        raise InputError(f"material name must be a string or a myoscale.Parameters, got {type(name).__name__} {name!r}")
    if parameters is not None and not isinstance(parameters, Mapping):
        raise InputError(f"parameters of {name!r} must be a mapping name -> value, got {type(parameters).__name__}")
    values = {**(parameters or {}), **overrides}
    if name in _SETS:
        return Material(_core.make_named_material(name=name, overrides=values), name)
    if name in _LAWS:
        return Material(_core.make_material(law=name, values=values), name)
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
    F = v.array("F", F, finite=False)  # values (finite, det F > 0) are checked in C++
    single = F.shape == (3, 3)
    if single:
        F = F[None]
    if F.ndim != 3 or F.shape[1:] != (3, 3):
        raise InputError(f"F must have shape (3, 3) or (n, 3, 3), got {F.shape}")
    n = F.shape[0]
    N = None
    if fibres is not None:
        N = v.array("fibres", fibres, finite=False)
        if N.shape == (3,):
            N = np.ascontiguousarray(np.broadcast_to(N, (n, 3)))
        if N.shape != (n, 3):
            raise InputError(f"fibres must have shape (3,) or ({n}, 3), got {N.shape}")
    a = None
    if activation is not None:
        if np.ndim(activation) == 0:  # one activation for all points
            a = np.full(n, v.array("activation", np.reshape(activation, 1), finite=False)[0])
        else:
            a = v.array("activation", activation, finite=False)
        if a.shape != (n,):
            raise InputError(f"activation must be a scalar or have shape ({n},), got {a.shape}")
    return F, N, a, single  # ranges (alpha in [0, 1], det F > 0, fibre length) are checked in C++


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
        v.memory("material evaluation", _response_bytes(F.shape[0], tangent, extras))
        return _response(self._core.evaluate(F=F, fibres=N, activation=a, tangent=_flag("tangent", tangent),
                                             threads=_threads(threads),
                                             extras=_flag("extras", extras)), single)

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
        v.memory("material evaluation", _response_bytes(F.shape[0], tangent, extras))
        # unknown labels and missing fibres are refused in C++ (MaterialAssignment::evaluate)
        return _response(self._core.evaluate(labels=lab, F=F, fibres=N, activation=a,
                                             tangent=_flag("tangent", tangent),
                                             threads=_threads(threads),
                                             extras=_flag("extras", extras)), single)


def _label(label) -> int:
    if isinstance(label, bool) or not isinstance(label, (int, np.integer)):
        raise InputError(f"labels must be integers, got {type(label).__name__} {label!r}")
    return int(label)


def _threads(threads) -> int:
    """A thread request (None: all); counts above the machine's are capped in C++, and here at int range."""
    return v.threads("threads", threads)


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be a bool, got {type(value).__name__} {value!r}")
    return bool(value)


def _response_bytes(n: int, tangent, extras) -> float:
    """Bytes of the outputs of n points: P (9), S and sigma (18) and W (1) with extras, A (81)."""
    return 8.0 * n * (9 + (19 if extras else 0) + (81 if tangent else 0))
