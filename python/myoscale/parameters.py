"""Model parameters, read from the one table each model declares in C++
(core/parameters.hpp; DESIGN.md "Parameters").

:class:`Parameters` is the one Python type for the parameters of any model
(``"fhn"``, ``"hh"``, ``"calcium"``, ``"huxley"``, material laws, ...): a
read-only mapping name -> value whose defaults, units, ranges and sources come
from C++, validated there with one message format
(``"<model>.<name> = <value> <unit> is outside <range>"``). It prints as a
table with units and round-trips to JSON and TOML (the study configs)::

    p = Parameters("fhn", set="S1", c5=10.0)   # a named set with one override
    p["c5"], p.c5                              # 10.0
    print(p.table())                           # name, value, unit, range, source
    Parameters.from_toml(p.to_toml()) == p     # True
"""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Dict, Iterator, List, Optional, Tuple

from . import _core
from .errors import InputError

__all__ = ["Parameters", "ParameterInfo", "models", "parameter_info", "named_sets", "describe"]


@dataclass(frozen=True)
class ParameterInfo:
    """One row of a model's table (read from C++)."""

    name: str
    unit: str
    description: str
    source: str
    default: Optional[float]  #: None: required (see ``required_by``)
    required_by: str
    lower: float
    upper: float
    lower_inclusive: bool
    upper_inclusive: bool
    range: str

    @property
    def required(self) -> bool:
        return self.default is None

    def contains(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        lo = value >= self.lower if self.lower_inclusive else value > self.lower
        hi = value <= self.upper if self.upper_inclusive else value < self.upper
        return lo and hi


_TABLES: Dict[str, dict] = {}


def _table(model: str) -> dict:
    if not isinstance(model, str):
        raise InputError(f"model must be a string naming a parameter table, got {type(model).__name__}")
    if model not in _TABLES:
        _TABLES[model] = _core.parameter_table(model)  # InputError listing the models
    return _TABLES[model]


def models() -> List[str]:
    """Every model with a parameter table."""
    return list(_core.parameter_models())


def parameter_info(model: str) -> Tuple[ParameterInfo, ...]:
    """The rows of a model's table."""
    return tuple(ParameterInfo(**row) for row in _table(model)["parameters"])


def named_sets(model: str) -> Dict[str, dict]:
    """The named sets of a model: name -> {description, source, values}."""
    return {s["name"]: dict(s) for s in _table(model)["sets"]}


class Parameters(Mapping):
    """Complete, validated parameter values of one model.

    ``Parameters(model)`` takes the defaults; ``set=`` starts from a named set
    (SPEC.md tables); ``values`` (a mapping) and keyword overrides replace
    entries. Unknown names, missing required values and values outside the
    declared range are refused by the C++ table with a message naming them.
    """

    __slots__ = ("_model", "_values", "_set")

    def __init__(self, model: str, values: Optional[Mapping] = None, *, set: Optional[str] = None, **overrides):
        table = _table(model)
        start: Dict[str, float] = {}
        if set is not None:
            sets = {s["name"]: s for s in table["sets"]}
            if set not in sets:
                known = ", ".join(sets) or "none"
                raise InputError(f"unknown parameter set {set!r} of {model}; known sets: {known}")
            start.update(sets[set]["values"])
        if values is not None:
            if not isinstance(values, Mapping):
                raise InputError(f"{model} values must be a mapping name -> number, got {type(values).__name__}")
            start.update(values)
        start.update(overrides)
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_set", set)
        object.__setattr__(self, "_values", dict(_core.resolve_parameters(model, start)))

    # -- mapping
    def __getitem__(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(f"{name!r} is not a parameter of {self._model}; its parameters are: "
                           + ", ".join(self._values)) from None

    def __iter__(self) -> Iterator[str]:
        # table order, not alphabetical
        return (row["name"] for row in _table(self._model)["parameters"])

    def __len__(self) -> int:
        return len(self._values)

    def __getattr__(self, name: str) -> float:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"{self._model} has no parameter {name!r}") from None

    def __setattr__(self, name, value):
        raise AttributeError("Parameters are immutable; use .replace(name=value)")

    def __eq__(self, other) -> bool:
        if isinstance(other, Parameters):
            return self._model == other._model and self._values == other._values
        return NotImplemented

    def __hash__(self):
        return hash((self._model, tuple(sorted(self._values.items()))))

    def __repr__(self) -> str:
        body = ", ".join(f"{k}={self._values[k]!r}" for k in self)
        return f"Parameters({self._model!r}, {body})"

    # -- derived objects
    @property
    def model(self) -> str:
        return self._model

    @property
    def set_name(self) -> Optional[str]:
        """The named set these values started from (None if none)."""
        return self._set

    @property
    def info(self) -> Tuple[ParameterInfo, ...]:
        return parameter_info(self._model)

    def replace(self, **changes) -> "Parameters":
        """A copy with some values changed (validated)."""
        return Parameters(self._model, {**self._values, **changes})

    def as_dict(self) -> Dict[str, float]:
        return {k: self._values[k] for k in self}

    def table(self) -> str:
        """A plain-text table: name, value, unit, range, default, source, description."""
        rows = [("name", "value", "unit", "range", "default", "source", "description")]
        for info in self.info:
            default = "required" if info.default is None else f"{info.default:g}"
            rows.append((info.name, f"{self._values[info.name]:g}", info.unit, info.range, default, info.source,
                         info.description))
        widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
        head = f"{self._model}" + (f" (set {self._set})" if self._set else "")
        lines = [head] + ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
        return "\n".join(lines)

    # -- files
    def to_json(self) -> str:
        return json.dumps({"model": self._model, "values": self.as_dict()}, indent=2)

    @classmethod
    def from_json(cls, text: str) -> "Parameters":
        try:
            d = json.loads(text)
            return cls(d["model"], d["values"])
        except (ValueError, KeyError, TypeError) as e:
            raise InputError(f"not a myoscale parameter JSON document ({e})") from None

    def to_toml(self) -> str:
        lines = [f'model = "{self._model}"', "", "[values]"]
        for k in self:
            units = next(i.unit for i in self.info if i.name == k)
            lines.append(f"{k} = {self._values[k]!r}  # {units}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, text: str) -> "Parameters":
        try:
            import tomllib  # Python >= 3.11
        except ImportError:  # pragma: no cover - Python < 3.11
            try:
                import tomli as tomllib
            except ImportError:
                raise InputError("reading TOML needs Python >= 3.11 or the tomli package") from None
        try:
            d = tomllib.loads(text)
            return cls(d["model"], d["values"])
        except (tomllib.TOMLDecodeError, KeyError, TypeError) as e:
            raise InputError(f"not a myoscale parameter TOML document ({e})") from None


def as_struct(cls, params=None, overrides: Optional[Mapping] = None, *, default: Optional[str] = None,
              name: str = "params"):
    """The bound C++ parameter struct ``cls`` (``_core.FhnParameters``, ...) for
    ``params`` given as a named set (str), a :class:`Parameters` of the model, a
    plain mapping name -> value, or a ``cls`` itself; ``None`` takes ``default``
    (a set name) or the table's defaults. ``overrides`` replace entries. Every
    model's public functions take their parameters through here, so defaults,
    units and ranges live only in the C++ table (which checks them)."""
    if params is None:
        params = default
    if isinstance(params, cls):
        out = params.copy()  # keeps non-table attributes (e.g. Huxley's g3_form)
        for k, val in (overrides or {}).items():
            if k not in cls.field_names:
                raise InputError(f"unknown parameter {k!r} of {cls.model}; its parameters are: "
                                 + ", ".join(cls.field_names))
            setattr(out, k, val)
        return out
    if params is None:
        values: Dict[str, float] = {}
    elif isinstance(params, str):
        values = dict(cls.named_set(params).as_dict())  # InputError listing the sets
    elif isinstance(params, Parameters):
        if params.model != cls.model:
            raise InputError(f"{name} is a Parameters of model {params.model!r}; this function needs "
                             f"{cls.model!r} (myoscale.Parameters({cls.model!r}, ...))")
        values = dict(params)
    elif isinstance(params, Mapping):
        bad = [k for k in params if not isinstance(k, str)]
        if bad:
            raise InputError(f"{name}: parameter names must be strings, got {bad[0]!r}")
        values = dict(params)
    else:
        raise InputError(f"{name} must be a parameter-set name, a myoscale.Parameters({cls.model!r}, ...), a "
                         f"mapping or a {cls.__name__}, got {type(params).__name__}")
    values.update(overrides or {})
    return cls(**values)  # unknown names, types and ranges refused in C++


def describe(model: Optional[str] = None) -> str:
    """Text for ``myoscale parameters [MODEL]``: the list of models with their
    named sets, or one model's full table (defaults) and its sets."""
    if model is None:
        lines = ["models with parameter tables (myoscale parameters MODEL for one):"]
        for m in models():
            t = _table(m)
            sets = ", ".join(s["name"] for s in t["sets"])
            lines.append(f"  {m:28s} {t['description']}" + (f"  [sets: {sets}]" if sets else ""))
        return "\n".join(lines)
    t = _table(model)
    required = [i.name for i in parameter_info(model) if i.required]
    lines = [f"{model}: {t['description']} ({t['source']})"]
    if required:
        first = t["sets"][0]["name"] if t["sets"] else None
        shown = Parameters(model, set=first) if first else None
        lines.append(f"required: {', '.join(required)}" + (f"; values shown are set {first}" if shown else ""))
    else:
        shown = Parameters(model)
    if shown is not None:
        lines.append(shown.table())
    else:
        for i in parameter_info(model):
            lines.append(f"  {i.name} [{i.unit}] in {i.range}: {i.description} ({i.source})")
    for s in t["sets"]:
        vals = ", ".join(f"{k} = {v:g}" for k, v in s["values"].items())
        lines.append(f"set {s['name']}: {s['description']} ({s['source']}): {vals}")
    return "\n".join(lines)
