"""Package-wide resources: the memory budget and thread counts (core/memory.hpp,
core/parallel.hpp).

Every size a user gives (nodes, steps, records, points) is turned into a byte
estimate before anything is allocated and refused above the budget with a
:class:`~myoscale.MemoryBudgetError` quoting both. The budget defaults to the
memory available now; :func:`set_memory_budget` overrides it.
"""
from __future__ import annotations

from typing import Optional

from . import _core

__all__ = ["memory_budget", "set_memory_budget", "available_memory", "require_memory", "max_threads"]


def memory_budget() -> float:
    """The memory budget in bytes (the available memory unless set)."""
    return float(_core.memory_budget())


def set_memory_budget(nbytes: Optional[float]) -> None:
    """Set the budget in bytes; ``None`` (or 0) returns to "the available memory"."""
    from . import _validate as v

    _core.set_memory_budget(0.0 if nbytes is None else v.nonnegative("nbytes", nbytes))


def available_memory() -> float:
    """Memory available to the process now, in bytes."""
    return float(_core.available_memory())


def require_memory(what: str, nbytes: float) -> None:
    """Raise MemoryBudgetError naming ``what`` if ``nbytes`` exceeds the budget."""
    _core.require_memory(str(what), float(nbytes))


def max_threads() -> int:
    """The most threads any loop starts; larger requests are capped to it."""
    return int(_core.max_threads())
