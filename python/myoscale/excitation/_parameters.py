"""Parameters of the excitation models as their bound C++ structs.

Every public function of :mod:`.fitzhugh_nagumo` and :mod:`.hodgkin_huxley`
takes ``params`` as a named set (str), a :class:`myoscale.Parameters` of the
model, a plain mapping name -> value, or the bound struct itself
(``_core.FhnParameters`` / ``_core.HhParameters``); defaults, units and ranges
live only in the C++ tables (core/parameters.hpp).
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import InputError
from ..parameters import Parameters


def bound_parameters(cls, params, default=None, name: str = "params"):
    """The bound struct ``cls`` (e.g. ``_core.FhnParameters``) for ``params``;
    ``None`` gives ``default`` (a set name) or the table's defaults."""
    if params is None:
        params = default
    if params is None:
        return cls()
    if isinstance(params, cls):
        return params
    if isinstance(params, str):
        return cls.named_set(params)  # InputError listing the sets
    if isinstance(params, Parameters):
        if params.model != cls.model:
            raise InputError(f"{name} is a Parameters of model {params.model!r}; this function needs "
                             f"{cls.model!r} (myoscale.Parameters({cls.model!r}, ...))")
        return cls(**dict(params))
    if isinstance(params, Mapping):
        bad = [k for k in params if not isinstance(k, str)]
        if bad:
            raise InputError(f"{name}: parameter names must be strings, got {bad[0]!r}")
        return cls(**dict(params))  # unknown names, types and ranges refused in C++
    raise InputError(f"{name} must be a parameter-set name, a myoscale.Parameters({cls.model!r}, ...), a mapping "
                     f"or a {cls.__name__}, got {type(params).__name__}")


def flag(name: str, value) -> bool:
    """A bool (or NumPy bool); anything else is refused rather than read as true/false."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
    return bool(value)
