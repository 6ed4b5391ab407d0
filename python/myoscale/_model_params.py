"""One way into a model's table-bound parameter struct (issue #11).

The public functions of a model accept ``params`` as a named set (str), a
:class:`myoscale.Parameters` of that model, a plain mapping name -> value or
the bound struct itself (``_core.CalciumParameters`` ...), plus keyword
overrides. Defaults, units and ranges live only in the C++ table; the struct
is built (and range-checked) there.
"""
from __future__ import annotations

from collections.abc import Mapping

from .errors import InputError
from .parameters import Parameters


def to_struct(cls, params, overrides=None, *, default: str, what: str = "params"):
    """``cls(**values)`` for params given as a set name, Parameters, a mapping or a ``cls``."""
    model = cls.model
    if params is None:
        params = default
    if isinstance(params, cls):
        values = params.as_dict()
    elif isinstance(params, str):
        values = dict(Parameters(model, set=params))  # InputError naming the unknown set
    elif isinstance(params, Parameters):
        if params.model != model:
            raise InputError(f"{what} must be {model} parameters, got Parameters of {params.model!r}")
        values = dict(params)
    elif isinstance(params, Mapping):
        values = dict(params)
    else:
        raise InputError(
            f"{what} must be a parameter-set name, myoscale.Parameters({model!r}), a mapping name -> value "
            f"or {cls.__name__}; got {type(params).__name__}"
        )
    if overrides:
        values.update(overrides)
    return cls(**values)
