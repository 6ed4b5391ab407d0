"""Run one benchmark in this process and print its result as one JSON line."""
from __future__ import annotations

import json
import resource
import sys
import time

from ._registry import discover


def main() -> None:
    name = sys.argv[1]
    quick = "--quick" in sys.argv[2:]
    fn = discover()[name]
    t0 = time.perf_counter()
    result = fn(quick)
    result.setdefault("figures", {})
    result.setdefault("ratios", {})
    result["wall_s"] = time.perf_counter() - t0
    result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    result["quick"] = quick
    print(json.dumps(result))


if __name__ == "__main__":
    main()
