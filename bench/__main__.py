"""Run benchmarks; see bench/__init__.py. Each benchmark runs in its own process
so that its peak memory (ru_maxrss) is its own."""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

from ._registry import discover


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    ap.add_argument("names", nargs="*", help="benchmarks to run (default: all); a topic prefix selects a group")
    ap.add_argument("--quick", action="store_true", help="small CI-sized problems (smoke test)")
    ap.add_argument("--out", default="bench-results", help="folder for the JSON results (default: bench-results)")
    ap.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    args = ap.parse_args(argv)

    registry = discover()
    if args.list:
        for name in registry:
            print(name)
        return 0
    chosen = [n for n in registry if not args.names or any(n == a or n.startswith(a) for a in args.names)]
    unknown = [a for a in args.names if not any(n == a or n.startswith(a) for n in registry)]
    if unknown:
        print(f"unknown benchmark(s): {', '.join(unknown)}; known: {', '.join(registry)}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    summary, failed = {}, []
    for name in chosen:
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "bench._worker", name] + (["--quick"] if args.quick else [])
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            failed.append(name)
            print(f"[FAIL] {name} ({wall:.1f} s)\n{proc.stderr[-4000:]}", file=sys.stderr)
            continue
        result = json.loads(proc.stdout.strip().splitlines()[-1])
        result["wall_s_total"] = wall
        summary[name] = result
        with open(os.path.join(args.out, f"{name}.json"), "w") as fh:
            json.dump(result, fh, indent=2)
        print(json.dumps({"benchmark": name, **result}))
    with open(os.path.join(args.out, "summary.json"), "w") as fh:
        json.dump({"quick": args.quick, "results": summary, "failed": failed}, fh, indent=2)
    print(f"bench: {len(summary)} ran, {len(failed)} failed; results in {args.out}/", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
