"""Timing and machine-bound helpers shared by the benchmarks."""
from __future__ import annotations

import os
import time
from typing import Callable

from myoscale import _core


def best_time(fn: Callable[[], object], repeat: int = 3, clock: Callable[[], float] = time.perf_counter) -> float:
    """Best time of `repeat` calls of fn (seconds): wall time by default; clock=time.process_time
    gives CPU time (meaningful for one-thread runs on a shared, oversubscribed machine)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def last_level_cache_bytes() -> int:
    """Size of the largest CPU cache (bytes), from sysfs; 32 MiB if unknown."""
    best = 0
    base = "/sys/devices/system/cpu/cpu0/cache"
    try:
        for entry in os.listdir(base):
            path = os.path.join(base, entry, "size")
            if os.path.exists(path):
                txt = open(path).read().strip()
                mult = {"K": 1024, "M": 1024 ** 2}.get(txt[-1], 1)
                best = max(best, int(txt.rstrip("KM")) * mult)
    except OSError:
        pass
    return best or 32 * 1024 ** 2


def stream_bandwidth(quick: bool) -> dict:
    """STREAM copy/triad bandwidth (GB/s) over arrays >= 4x the last-level cache."""
    llc = last_level_cache_bytes()
    n = max(4 * llc // 8, 1_000_000)
    if quick:
        n = min(n, 4_000_000)
    return _core.stream_bandwidth(int(n), 3 if quick else 10, 1)
