"""Find the benchmarks: every bench/bench_*.py module's BENCHMARKS dict."""
from __future__ import annotations

import importlib
import pkgutil
from typing import Callable, Dict

import bench


def discover() -> Dict[str, Callable[[bool], dict]]:
    found: Dict[str, Callable[[bool], dict]] = {}
    for info in sorted(pkgutil.iter_modules(bench.__path__), key=lambda i: i.name):
        if not info.name.startswith("bench_"):
            continue
        mod = importlib.import_module(f"bench.{info.name}")
        for name, fn in getattr(mod, "BENCHMARKS", {}).items():
            if name in found:
                raise RuntimeError(f"benchmark name {name!r} defined twice")
            found[name] = fn
    return found
