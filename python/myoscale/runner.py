"""The study runner behind ``myoscale run CONFIG.toml``: a registry of study kinds and one way to run them.

A study kind is a function ``run(config, folder, report)`` registered with::

    @study("voxel_mechanics", sections=("model", "tissues", "materials", ...), check=check_fn,
           doc="quasi-static mechanics of a voxel model")
    def run_voxel_mechanics(config, folder, report): ...

``sections`` names the config sections it reads (myoscale.config.SECTIONS declares them once);
``check(values, problems)`` adds the cross-key problems (appending messages that name the keys)
that the per-key declarations cannot see, so the whole config is validated before any work.
The function writes its files into ``folder`` (a :class:`myoscale.output.ResultsFolder`) and
calls ``report(message)`` for progress.

:func:`run_config` validates the config, checks the output folder, writes the resolved
``config.toml`` first and the manifest last (a run killed midway leaves no ``manifest.json``,
so its folder does not look complete). ``resume=True`` skips a run whose folder is complete
and holds the same resolved config; an incomplete folder is run again from the start, or, for a
study registered with ``resumable=True``, continued from its checkpoints (refused if the folder
holds another config).
"""
from __future__ import annotations

import importlib
import os
import sys
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

from .errors import InputError

__all__ = ["StudyKind", "study", "study_kinds", "run_config", "RESOLVED_CONFIG"]

RESOLVED_CONFIG = "config.toml"
#: modules that register the built-in study kinds (imported on first use)
_BUILTIN = ("myoscale.studies.voxel_mechanics",
            "myoscale.studies.rve",
            "myoscale.studies.pipeline",
            "myoscale.studies.image_studies")


@dataclass(frozen=True)
class StudyKind:
    name: str
    run: Callable
    sections: Tuple[str, ...]
    check: Optional[Callable] = None
    doc: str = ""
    resumable: bool = False  #: run(config, folder, report, resume=bool): continues from its checkpoints


_KINDS: Dict[str, StudyKind] = {}
_loaded = False


def study(name: str, *, sections, check: Optional[Callable] = None, doc: str = "", resumable: bool = False):
    """Register a study kind (a decorator; see the module docstring)."""
    from .config import SECTIONS

    if not isinstance(name, str) or not name.isidentifier():
        raise InputError(f"study name must be an identifier-like string, got {name!r}")
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        raise InputError(f"sections of study {name!r}: unknown {unknown}; known: {', '.join(SECTIONS)}")

    def register(func):
        if name in _KINDS and _KINDS[name].run is not func:
            raise InputError(f"study kind {name!r} is already registered")
        _KINDS[name] = StudyKind(name, func, tuple(sections), check, doc, resumable)
        return func
    return register


def study_kinds() -> Dict[str, StudyKind]:
    """name -> StudyKind of every registered study (the built-in ones imported first)."""
    global _loaded
    if not _loaded:
        for mod in _BUILTIN:
            importlib.import_module(mod)
        _loaded = True
    return dict(_KINDS)


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def run_config(config, out, *, resume: bool = False, report: Optional[Callable[[str], None]] = _stderr,
               command: Optional[str] = None) -> dict:
    """Run a study from a config (a path or a myoscale.config.Config) into folder `out`.

    Returns ``{"folder": path, "skipped": bool, "summary": whatever the study returned}``.
    Everything (config, output location) is checked before any work; errors are myoscale
    errors naming the key; Ctrl-C raises myoscale.Interrupted and leaves no manifest.
    """
    from . import _validate
    from .config import Config, load_config
    from .output import MANIFEST, ResultsFolder, check_output_folder, verify_folder

    resume = _validate.flag("resume", resume)
    cfg = config if isinstance(config, Config) else load_config(config)
    report = report or (lambda message: None)
    if not callable(report):
        raise InputError(f"report must be a callable (message) -> None, got {report!r}")
    path = check_output_folder(out, [RESOLVED_CONFIG])
    resolved = cfg.to_toml()
    if resume and os.path.isfile(os.path.join(path, MANIFEST)):
        saved = os.path.join(path, RESOLVED_CONFIG)
        old = open(saved, encoding="utf-8").read() if os.path.isfile(saved) else None
        if old != resolved:
            raise InputError(f"--resume: {path!r} holds a complete run of a different config; "
                             "use another --out, or run without --resume to replace it")
        problems = verify_folder(path)
        if not problems:
            report(f"{cfg.kind}: {path} is complete for this config; nothing to do (--resume)")
            return {"folder": path, "skipped": True, "summary": None}
        report(f"{cfg.kind}: {path} has a manifest but {problems[0]}; running again")
    elif resume and os.path.isdir(path):
        saved = os.path.join(path, RESOLVED_CONFIG)
        if study_kinds()[cfg.kind].resumable and os.path.isfile(saved):
            if open(saved, encoding="utf-8").read() != resolved:
                raise InputError(f"--resume: {path!r} holds an incomplete run of a different config; "
                                 "use another --out, or run without --resume to start it afresh")
            report(f"{cfg.kind}: resuming the incomplete run in {path} from its checkpoints")
        else:
            report(f"{cfg.kind}: {path} holds no complete run; starting from the beginning")
    kind = study_kinds()[cfg.kind]
    folder = ResultsFolder(path, [RESOLVED_CONFIG], command=command)
    folder.write_text(RESOLVED_CONFIG, resolved)
    summary = kind.run(cfg, folder, report, resume=resume) if kind.resumable else kind.run(cfg, folder, report)
    folder.close()
    report(f"{cfg.kind}: wrote {path} ({len(folder.files)} files, manifest last)")
    return {"folder": path, "skipped": False, "summary": summary}
