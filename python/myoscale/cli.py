"""Command line: `myoscale demo` (the main job on a bundled default) and friends."""
from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="myoscale", description="Multi-scale skeletal-muscle simulation.")
    ap.add_argument("--version", action="store_true", help="print the version and exit")
    sub = ap.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="run the bundled default (FitzHugh-Nagumo stimulated cable) and write results")
    demo.add_argument("--out", default="myoscale-out", help="output folder (default: myoscale-out)")
    args = ap.parse_args(argv)
    if args.version:
        from . import __version__

        print(__version__)
        return 0
    if args.command == "demo":
        from .demo import run_demo

        run_demo(args.out)
        return 0
    ap.print_help()
    return 0


if __name__ == "__main__":
    sys.exit(main())
