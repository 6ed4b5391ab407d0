"""Command line: `myoscale demo` (the main job: the coupled pipeline's rate-coding study on a
bundled small muscle, SPEC.md §11), `myoscale parameters [MODEL]` (the parameter tables: units,
defaults, ranges, sources, named sets), `myoscale run CONFIG.toml [--out DIR] [--resume]` (a
study from a config file; `myoscale run --resume DIR` continues the interrupted run in DIR from
its saved config and checkpoints; `myoscale run --describe [KIND]` lists the study kinds and
every config key) and friends.

Exit status: 0 on success, 2 for usage errors (bad arguments, an output folder that
cannot be used -- checked before any computation), 1 when the model fails
(``myoscale.Error``) or a file cannot be written, 130 on Ctrl-C. Expected errors are
reported as one line on stderr, ``myoscale: error: ...``, never as a traceback.
"""
from __future__ import annotations

import argparse
import shlex
import sys

__all__ = ["main", "EXIT_OK", "EXIT_FAILURE", "EXIT_USAGE", "EXIT_INTERRUPTED"]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit status 2)."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"myoscale: error: {message} (see '{self.prog} --help')\n")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="myoscale", description="Multi-scale skeletal-muscle simulation.")
    ap.add_argument("--version", action="store_true", help="print the version and exit")
    sub = ap.add_subparsers(dest="command", parser_class=_Parser)
    demo = sub.add_parser("demo", help="run the main job on a bundled small muscle: the coupled pipeline "
                                       "(excitation -> calcium -> activation -> mechanics -> force) for stimulus "
                                       "trains every 5, 10, 15 ms (rate coding, SPEC.md §11); about 2 minutes")
    demo.add_argument("--out", default="myoscale-out",
                      help="output folder (default: myoscale-out); missing parent folders are created, "
                           "existing result files in it are replaced")
    params = sub.add_parser("parameters", help="list the models with parameter tables, or print one table "
                                                  "(units, defaults, ranges, sources, named sets)")
    params.add_argument("model", nargs="?", help="a model, e.g. fhn, hh, calcium, huxley, blemker_muscle")
    params.add_argument("--set", dest="set_name", help="print the values of this named set (with --format)")
    params.add_argument("--format", choices=("text", "json", "toml"), default="text",
                        help="text (default), or a json/toml parameter file that myoscale.Parameters reads back")
    run = sub.add_parser("run", help="run a study from a TOML config (myoscale run --describe lists the keys)")
    run.add_argument("config", nargs="?", help="the config file (TOML)")
    run.add_argument("--out", help="output folder (default: myoscale-out/<config name>); missing parents are "
                                   "created, existing result files in it are replaced")
    run.add_argument("--resume", nargs="?", const=True, default=False, metavar="DIR",
                     help="do nothing if the folder already holds a complete run of this config; continue an "
                          "incomplete one from its checkpoints (studies that have them, e.g. pipeline; others run "
                          "again from the start). --resume DIR without a config resumes DIR with its saved "
                          "config.toml")
    run.add_argument("--describe", nargs="?", const="", metavar="KIND",
                     help="print the study kinds, or every section and key of KIND (type, unit, default), and exit")
    return ap


def _run_study(args, command: str) -> int:
    import os

    from .config import describe
    from .runner import RESOLVED_CONFIG, run_config

    if args.describe is not None:
        print(describe(args.describe or None))
        return EXIT_OK
    resume = args.resume
    if isinstance(resume, str):  # --resume DIR
        if args.config is None and os.path.isdir(resume):
            args.config, args.out = os.path.join(resume, RESOLVED_CONFIG), args.out or resume
            if not os.path.isfile(args.config):
                return _fail(f"run --resume {resume}: no {RESOLVED_CONFIG} in it (not a results folder)", EXIT_USAGE)
        elif args.config is None:  # --resume CONFIG.toml
            args.config = resume
        else:
            return _fail(f"run: give either CONFIG.toml --resume or --resume DIR, not both ({args.config}, "
                         f"{resume})", EXIT_USAGE)
        resume = True
    if args.config is None:
        return _fail("run: give a config file (myoscale run CONFIG.toml) or --describe", EXIT_USAGE)
    out = args.out or os.path.join("myoscale-out", os.path.splitext(os.path.basename(args.config))[0])
    run_config(args.config, out, resume=resume, command=command)
    return EXIT_OK


def _parameters(args) -> int:
    from .parameters import Parameters, describe

    if args.model is None:
        print(describe())
        return EXIT_OK
    if args.format == "text" and args.set_name is None:
        print(describe(args.model))
        return EXIT_OK
    p = Parameters(args.model, set=args.set_name)
    print(p.table() if args.format == "text" else p.to_json() if args.format == "json" else p.to_toml(), end="\n")
    return EXIT_OK


def _fail(message: str, status: int) -> int:
    print(f"myoscale: error: {message}", file=sys.stderr)
    return status


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    try:
        return _run(args, "myoscale " + shlex.join(argv))
    except KeyboardInterrupt:
        print("myoscale: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _run(args, command: str) -> int:
    if args.version:
        from . import __version__

        print(__version__)
        return EXIT_OK
    from . import Error, InputError

    if args.command == "parameters":
        try:
            return _parameters(args)
        except InputError as exc:
            return _fail(str(exc), EXIT_USAGE)
    if args.command not in ("demo", "run"):
        _parser().print_help()
        return EXIT_OK
    from .output import OutputLocationError

    try:
        if args.command == "run":
            return _run_study(args, command)
        from .demo import run_demo

        run_demo(args.out, command=command)
    except OutputLocationError as exc:
        return _fail(str(exc), EXIT_USAGE)
    except InputError as exc:
        if args.command == "run":  # a config or input-file problem: a usage error
            return _fail(str(exc), EXIT_USAGE)
        return _fail(f"{type(exc).__name__}: {exc}", EXIT_FAILURE)
    except Error as exc:
        return _fail(f"{type(exc).__name__}: {exc}", EXIT_FAILURE)
    except OSError as exc:  # a write failed after the checks (disk full, folder removed meanwhile, ...)
        where = f" {exc.filename!r}" if exc.filename else ""
        return _fail(f"cannot write{where}: {exc.strerror or exc}", EXIT_FAILURE)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
