"""Every public callable has bad-input cases (issue #10).

Walks every public module of the package (no leading underscore), reads its
``__all__`` and fails when a callable it exports has no case in any
``test_bad_input_<area>.py`` (``CASES``) and no exemption (``EXEMPT``, with a
reason). The cases themselves run in their area modules.
"""
import importlib
import inspect
import pathlib
import pkgutil
import sys

import pytest

import myoscale

from _bad_input import resolve

HERE = pathlib.Path(__file__).parent


def _area_modules():
    mods = []
    for path in sorted(HERE.glob("test_bad_input_*.py")):
        if str(HERE) not in sys.path:
            sys.path.insert(0, str(HERE))
        mods.append(importlib.import_module(path.stem))
    return mods


def _public_modules():
    out = [myoscale]
    for info in pkgutil.walk_packages(myoscale.__path__, "myoscale."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        out.append(importlib.import_module(info.name))
    return out


def test_every_public_module_declares_all():
    missing = [m.__name__ for m in _public_modules() if not hasattr(m, "__all__")]
    assert not missing, f"public modules without __all__: {missing}"


def test_every_public_callable_has_bad_input_cases():
    covered, exempt = set(), set()
    for mod in _area_modules():
        for case in getattr(mod, "CASES", []):
            covered.add(id(resolve(case.target)))
        for target, reason in getattr(mod, "EXEMPT", {}).items():
            assert reason, f"exemption of {target} has no reason"
            exempt.add(id(resolve(target)))
    uncovered = []
    for m in _public_modules():
        for name in getattr(m, "__all__", []):
            obj = getattr(m, name)
            if inspect.ismodule(obj) or not callable(obj):
                continue
            if id(obj) not in covered and id(obj) not in exempt:
                uncovered.append(f"{m.__name__}.{name}")
    assert not uncovered, "public callables with no bad-input case:\n  " + "\n  ".join(sorted(set(uncovered)))
