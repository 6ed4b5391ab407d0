"""Machine bounds measured in every run: memory bandwidth (STREAM copy/triad)."""
from ._common import last_level_cache_bytes, stream_bandwidth


def stream(quick: bool) -> dict:
    s = stream_bandwidth(quick)
    return {
        "figures": {"copy_GBps": s["copy_gbs"], "triad_GBps": s["triad_gbs"], "array_doubles": s["n"],
                    "llc_bytes": last_level_cache_bytes()},
        "ratios": {},
        "notes": "single-thread STREAM-like copy (16 B/elem) and triad (24 B/elem)",
    }


BENCHMARKS = {"core_stream": stream}
