"""Shared machinery of the bad-input tests (issue #10).

Each area has a module ``tests/python/test_bad_input_<area>.py`` that defines

    CASES = [Case("myoscale.chemistry.simulate_calcium",
                  lambda: chemistry.simulate_calcium([[0.1]], t_end="1", dt=1e-3),
                  InputError, "t_end"), ...]
    EXEMPT = {"myoscale.chemistry.CalciumResult": "result container built by the package"}

and runs them with ``@pytest.mark.parametrize("case", CASES, ids=str)`` /
``run_case(case)``. ``test_bad_input.py`` walks every public module's
``__all__`` and fails when a public callable has no case and no exemption.

A case passes when the call raises the given myoscale error type and the
message names the argument (``names``: a regular expression, searched
case-insensitively), not an exact wording a later refactor may change.
"""
from __future__ import annotations

import importlib
import re
from dataclasses import dataclass
from typing import Callable, Type

import myoscale


@dataclass(frozen=True)
class Case:
    target: str                    #: dotted name of the public callable under test
    call: Callable[[], object]     #: the bad call
    error: Type[BaseException] = myoscale.InputError
    names: str = ""                #: regex the message must contain (the argument's name)
    label: str = ""                #: what is bad (shown in the test id)

    def __str__(self) -> str:
        return f"{self.target.replace('myoscale.', '')}[{self.label or self.names}]"


def resolve(target: str):
    """The object a dotted name refers to (module attribute path)."""
    parts = target.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for p in parts[i:]:
            obj = getattr(obj, p)
        return obj
    raise ImportError(target)


def run_case(case: Case) -> None:
    assert issubclass(case.error, myoscale.Error), f"{case}: expected errors must be myoscale errors"
    resolve(case.target)  # the target exists
    try:
        case.call()
    except case.error as e:
        msg = str(e)
        if case.names:
            assert re.search(case.names, msg, re.IGNORECASE), f"{case}: message does not name {case.names!r}: {msg}"
        assert "\n" not in msg.strip() or len(msg) < 2000, f"{case}: message is a dump: {msg[:200]}"
        return
    except Exception as e:  # noqa: BLE001 - the point: anything else is a defect
        raise AssertionError(f"{case}: raised {type(e).__name__}: {e} (wanted {case.error.__name__})") from e
    raise AssertionError(f"{case}: no error raised (wanted {case.error.__name__})")
