"""The one configuration format of myoscale's studies (``myoscale run CONFIG.toml``).

A config is a TOML file (read with tomllib / tomli) of sections -- ``[study]`` (the kind of
study), ``[model]``, ``[tissues]``, ``[materials]``, ``[[boundary]]``, ``[activation]``,
``[solver]``, ``[output]`` -- whose keys are declared ONCE here, in :data:`SECTIONS` (key, type,
unit, default, doc). That declaration drives the validation and the documentation
(:func:`describe`, ``myoscale run --describe``); each study kind (myoscale.runner) picks the
sections it uses.

Quantities are plain numbers in the unit the key documents (SPEC.md §0: lengths cm, times ms,
stresses N/cm^2, potentials mV, forces N) or strings with a unit, converted: ``"5 ms"``,
``"2 mm"``, ``"30 kPa"``. A unit of the wrong dimension (``spacing = "5 ms"``) is refused, as
are unknown keys and sections (with a "did you mean"), wrong types, values out of range and
keys that do not apply (``model.labels`` with ``source = "box"``). Everything is checked before
any work starts; all problems are reported together, each naming the key, the value and the
unit. Relative paths are relative to the config file's folder.

:func:`load_config` returns a :class:`Config`: the fully resolved values (defaults filled in,
units converted, paths absolute, material sets expanded to all their parameter values), which
``Config.to_toml()`` writes back as a config that loads to the same values (saved beside the
results as ``config.toml``).

    cfg = load_config("examples/voxel_mechanics.toml")
    cfg["model"]["spacing"]              # [0.1, 0.1, 0.2]  (cm, from "1 mm", ...)
    print(describe("voxel_mechanics"))   # every section and key with type, unit, default, doc
"""
from __future__ import annotations

import difflib
import json
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from .errors import InputError

__all__ = ["ConfigError", "Config", "Key", "Section", "SECTIONS", "TISSUES", "UNITS", "convert", "load_config",
           "parse_config", "describe", "dumps_toml"]


class ConfigError(InputError):
    """A configuration is invalid; ``.problems`` lists every problem found (each naming its key)."""

    def __init__(self, problems: Sequence[str], source: str = "config"):
        self.problems = list(problems)
        shown = self.problems[:12]
        more = f"\n  ... and {len(self.problems) - len(shown)} more" if len(self.problems) > len(shown) else ""
        head = f"{source}: " if len(shown) == 1 else f"{source}: {len(self.problems)} problems:\n  "
        super().__init__(head + "\n  ".join(shown) + more)


# ----------------------------------------------------------------------------------------- units
#: unit -> (dimension, factor to the dimension's SPEC.md §0 unit: cm, ms, N/cm^2, N, mV, ...)
UNITS: Dict[str, Tuple[str, float]] = {
    "cm": ("length", 1.0), "mm": ("length", 0.1), "um": ("length", 1e-4), "nm": ("length", 1e-7),
    "m": ("length", 100.0),
    "ms": ("time", 1.0), "s": ("time", 1000.0), "us": ("time", 1e-3), "min": ("time", 60000.0),
    "N/cm^2": ("stress", 1.0), "Pa": ("stress", 1e-4), "kPa": ("stress", 0.1), "MPa": ("stress", 100.0),
    "GPa": ("stress", 1e5), "N/mm^2": ("stress", 100.0), "N/m^2": ("stress", 1e-4),
    "N": ("force", 1.0), "mN": ("force", 1e-3), "kN": ("force", 1e3), "uN": ("force", 1e-6),
    "N/cm^3": ("stiffness per volume", 1.0), "N/mm^3": ("stiffness per volume", 1e3),
    "N/m^3": ("stiffness per volume", 1e-6),
    "mV": ("potential", 1.0), "V": ("potential", 1e3), "uV": ("potential", 1e-3),
    "Hz": ("frequency", 1.0), "kHz": ("frequency", 1e3), "1/s": ("frequency", 1.0), "1/ms": ("frequency", 1e3),
    "1": ("dimensionless", 1.0), "%": ("dimensionless", 0.01),
}
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_QUANTITY_RE = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")


def _normal_unit(unit: str) -> str:
    u = unit.replace(" ", "").replace("²", "^2").replace("³", "^3").replace("µ", "u").replace("μ", "u")
    return re.sub(r"(?<=[a-zA-Z])([23])$", r"^\1", u)  # N/cm2 -> N/cm^2


def _units_of(dimension: str) -> str:
    return ", ".join(u for u, (d, _) in UNITS.items() if d == dimension)


def convert(key: str, value, unit: str) -> float:
    """`value` (a number in `unit`, or a string "<number> <unit>") in `unit`, as a float.

    Raises InputError naming `key` for a wrong type, an unknown unit, a unit of another
    dimension or a non-finite number.
    """
    if unit not in UNITS:
        raise InputError(f"{key}: the schema's unit {unit!r} is not in the unit table")  # pragma: no cover
    dim, factor = UNITS[unit]
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise InputError(f"{key} = {value!r}: expected a number in {unit} or a string with a unit "
                         f"(e.g. \"{_example(unit)}\"), got {type(value).__name__}")
    if isinstance(value, str):
        m = _QUANTITY_RE.match(value)
        if not m:
            raise InputError(f"{key} = {value!r}: expected a number with a unit, e.g. \"{_example(unit)}\"")
        number, given = float(m.group(1)), _normal_unit(m.group(2))
        if not given:
            raise InputError(f"{key} = {value!r}: a string needs a unit (\"{_example(unit)}\"); "
                             f"a plain number is taken in {unit}")
        if given not in UNITS:
            close = difflib.get_close_matches(given, UNITS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise InputError(f"{key} = {value!r}: unknown unit {m.group(2)!r}{hint}; {dim} units: {_units_of(dim)}")
        gdim, gfactor = UNITS[given]
        if gdim != dim:
            raise InputError(f"{key} = {value!r}: {given} is a {gdim} unit, but {key} is a {dim} "
                             f"(in {unit}; e.g. {_units_of(dim)})")
        out = number * gfactor / factor
    else:
        out = float(value)
    if not math.isfinite(out):
        raise InputError(f"{key} = {value!r} is not a finite number ({unit})")
    return out


def _example(unit: str) -> str:
    return {"length": "2 mm", "time": "5 ms", "stress": "30 kPa", "force": "1 N", "potential": "10 mV",
            "frequency": "50 Hz", "stiffness per volume": "1e5 N/cm^3", "dimensionless": "50 %"}[UNITS[unit][0]]


# ---------------------------------------------------------------------------------------- schema
class _Required:
    def __repr__(self):
        return "required"


REQUIRED = _Required()
#: tissue names of a label table (SPEC.md §9.1; myoscale.imaging.TissueTable uses the same)
TISSUES = ("muscle", "aponeurosis", "tendon", "connective", "fat", "bone", "background")
#: tissues that never become nodes
NON_NODE_TISSUES = ("bone", "background")


@dataclass(frozen=True)
class Key:
    """One configuration key.

    kind: "quantity" (float in ``unit``; numbers or "<number> <unit>" strings), "int", "bool",
    "str", "choice" (one of ``choices``), "path" (a file or folder that must exist; relative to
    the config file) or "strings" (a list of strings). ``length``: a list of exactly that many
    items (a single value is repeated when ``broadcast``; 0: any length >= 1). ``minimum``/``above``/``maximum``:
    inclusive/exclusive/inclusive bounds. ``only``: the values of the section's selector key
    for which the key applies (empty: always). default REQUIRED: must be given; None: optional.
    """

    name: str
    kind: str
    doc: str
    default: Any = REQUIRED
    unit: str = "1"
    choices: Tuple[str, ...] = ()
    length: Optional[int] = None
    broadcast: bool = False
    minimum: Optional[float] = None
    above: Optional[float] = None
    maximum: Optional[float] = None
    only: Tuple[str, ...] = ()

    def type_text(self) -> str:
        base = {"quantity": "number", "choice": "|".join(self.choices)}.get(self.kind, self.kind)
        if self.length == 0:
            return f"{base}[]"
        return f"{base}[{self.length}]" if self.length else base

    def range_text(self) -> str:
        parts = []
        if self.above is not None:
            parts.append(f"> {self.above:g}")
        if self.minimum is not None:
            parts.append(f">= {self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum:g}")
        return ", ".join(parts)


@dataclass(frozen=True)
class Section:
    """A config section: a table (``[name]``), an array of tables (``[[name]]``, kind "array")
    or a map of free names to entries checked by ``entry`` (kind "map")."""

    name: str
    doc: str
    keys: Tuple[Key, ...] = ()
    kind: str = "table"
    selector: Optional[str] = None
    entry: Optional[Callable[[str, str, Any, List[str]], Any]] = None
    entry_doc: str = ""
    required: bool = False


def _check_number(key: Key, label: str, x: float, problems: List[str]) -> bool:
    u = "" if key.unit == "1" else f" {key.unit}"
    if key.above is not None and not x > key.above:
        problems.append(f"{label} = {x:g}{u} must be > {key.above:g}{u}")
        return False
    if key.minimum is not None and not x >= key.minimum:
        problems.append(f"{label} = {x:g}{u} must be >= {key.minimum:g}{u}")
        return False
    if key.maximum is not None and not x <= key.maximum:
        problems.append(f"{label} = {x:g}{u} must be <= {key.maximum:g}{u}")
        return False
    return True


def _scalar(key: Key, label: str, value, base_dir: str, problems: List[str]):
    """One value of `key` (not a list), converted; None (with a problem recorded) when bad."""
    k = key.kind
    try:
        if k == "quantity":
            x = convert(label, value, key.unit)
            return x if _check_number(key, label, x, problems) else None
        if k == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                problems.append(f"{label} = {value!r}: expected an integer, got {type(value).__name__}")
                return None
            return value if _check_number(key, label, value, problems) else None
        if k == "bool":
            if not isinstance(value, bool):
                problems.append(f"{label} = {value!r}: expected true or false, got {type(value).__name__}")
                return None
            return value
        if not isinstance(value, str):
            problems.append(f"{label} = {value!r}: expected a string, got {type(value).__name__}")
            return None
        if k == "choice" and value not in key.choices:
            close = difflib.get_close_matches(value, key.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"{label} = {value!r} is not one of {', '.join(map(repr, key.choices))}{hint}")
            return None
        if k == "path":
            path = os.path.normpath(os.path.join(base_dir, os.path.expanduser(value)))
            if not os.path.exists(path):
                problems.append(f"{label} = {value!r}: no such file or folder ({path})")
                return None
            return path
        return value
    except InputError as exc:
        problems.append(str(exc))
        return None


def _value(key: Key, label: str, value, base_dir: str, problems: List[str]):
    if key.kind == "strings":
        if not isinstance(value, list) or not all(isinstance(s, str) for s in value):
            problems.append(f"{label} = {value!r}: expected a list of strings")
            return None
        return list(value)
    if key.length is None:
        return _scalar(key, label, value, base_dir, problems)
    if key.length == 0:  # a list of any length >= 1 (a single value is a list of one)
        items = value if isinstance(value, list) else [value]
        if not items:
            problems.append(f"{label} = []: expected at least one value")
            return None
        out = [_scalar(key, f"{label}[{i}]", x, base_dir, problems) for i, x in enumerate(items)]
        return None if any(x is None for x in out) else out
    if not isinstance(value, list):
        if key.broadcast:
            x = _scalar(key, label, value, base_dir, problems)
            return None if x is None else [x] * key.length
        problems.append(f"{label} = {value!r}: expected a list of {key.length} values")
        return None
    if len(value) != key.length:
        problems.append(f"{label} = {value!r}: expected {key.length} values, got {len(value)}")
        return None
    out = [_scalar(key, f"{label}[{i}]", v, base_dir, problems) for i, v in enumerate(value)]
    return None if any(x is None for x in out) else out


def _unknown(label: str, name: str, known: Sequence[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"unknown key {label}{hint} (known: {', '.join(known)})"


def _table(section: Section, label: str, doc, base_dir: str, problems: List[str]) -> Optional[dict]:
    if not isinstance(doc, dict):
        problems.append(f"{label} must be a table, got {type(doc).__name__} {doc!r}")
        return None
    keys = {k.name: k for k in section.keys}
    for name in doc:
        if name not in keys:
            problems.append(_unknown(f"{label}.{name}", name, list(keys)))
    variant = None
    if section.selector:
        sel = keys[section.selector]
        if section.selector in doc:
            variant = _value(sel, f"{label}.{section.selector}", doc[section.selector], base_dir, problems)
        elif sel.default is REQUIRED:
            problems.append(f"{label}.{section.selector} is required (one of {', '.join(map(repr, sel.choices))})")
        else:
            variant = sel.default
    out = {} if variant is None else {section.selector: variant}
    for key in section.keys:
        if key.name == section.selector or (key.only and variant is None):
            continue  # the selector is done; without a valid selector the variant keys cannot be judged
        kl = f"{label}.{key.name}"
        applies = not key.only or variant in key.only
        if key.name in doc:
            if not applies:
                problems.append(f"{kl} does not apply with {section.selector} = {variant!r} "
                                f"(only with {' or '.join(map(repr, key.only))})")
                continue
            x = _value(key, kl, doc[key.name], base_dir, problems)
            if x is not None:
                out[key.name] = x
        elif applies:
            if key.default is REQUIRED:
                cond = f" with {section.selector} = {variant!r}" if key.only else ""
                problems.append(f"{kl} is required{cond} ({key.doc})")
            elif key.default is not None:
                out[key.name] = list(key.default) if isinstance(key.default, (list, tuple)) else key.default
    return out


def _section(section: Section, doc, base_dir: str, problems: List[str]):
    label = section.name
    if section.kind == "array":
        if isinstance(doc, dict):
            doc = [doc]
        if not isinstance(doc, list):
            problems.append(f"{label} must be an array of tables ([[{label}]]), got {type(doc).__name__}")
            return []
        return [t for i, item in enumerate(doc)
                if (t := _table(section, f"{label}[{i}]", item, base_dir, problems)) is not None]
    if section.kind == "map":
        if not isinstance(doc, dict):
            problems.append(f"{label} must be a table of name = value entries, got {type(doc).__name__}")
            return {}
        out = {}
        for name, value in doc.items():
            name = str(name)  # TOML keys are strings; a mapping from Python may use ints (labels)
            x = section.entry(f"{label}.{name}", name, value, problems)
            if x is not None:
                out[name] = x
        return out
    return _table(section, label, doc, base_dir, problems)


# -------------------------------------------------------------------- the sections of the studies
def _tissue_entry(label: str, name: str, value, problems: List[str]):
    if not re.fullmatch(r"\d+", name):
        problems.append(f"{label}: tissue labels are non-negative integers (\"1\" = \"muscle\"), got {name!r}")
        return None
    if value not in TISSUES:
        close = difflib.get_close_matches(str(value), TISSUES, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{label} = {value!r} is not a tissue{hint}; tissues: {', '.join(TISSUES)}")
        return None
    return value


def _material_entry(label: str, name: str, value, problems: List[str]):
    """tissue = "set or law name"  or  [materials.<tissue>] set = "...", <parameter> = value (unit)."""
    from .mechanics.materials import law_info, list_laws, named_sets

    node_tissues = [t for t in TISSUES if t not in NON_NODE_TISSUES]
    if name not in node_tissues:
        close = difflib.get_close_matches(name, node_tissues, n=1) if name not in TISSUES else []
        hint = f"; did you mean {close[0]!r}?" if close else ""
        problems.append(f"{label}: materials are given per node tissue ({', '.join(node_tissues)}), "
                        f"not {name!r}{hint}")
        return None
    if isinstance(value, str):
        value = {"set": value}
    if not isinstance(value, dict):
        problems.append(f"{label} = {value!r}: expected a material set name (myoscale parameters lists them) "
                        "or a table with set = ... and parameter overrides")
        return None
    if "set" not in value:
        problems.append(f"{label}.set is required: a material set or law name (myoscale parameters lists them)")
        return None
    sets, laws = named_sets(), list_laws()
    set_name = value["set"]
    if not isinstance(set_name, str) or (set_name not in sets and set_name not in laws):
        close = difflib.get_close_matches(str(set_name), list(sets) + laws, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        problems.append(f"{label}.set = {set_name!r} is not a material set or law{hint}; "
                        f"sets: {', '.join(sets)}; laws: {', '.join(laws)}")
        return None
    law = sets[set_name].law if set_name in sets else set_name
    info = law_info(law)
    overrides, ok = {}, True
    for pname, pvalue in value.items():
        if pname == "set":
            continue
        if pname not in info.parameter_names:
            problems.append(_unknown(f"{label}.{pname}", pname, list(info.parameter_names)).replace(
                "unknown key", f"unknown parameter of {law}:"))
            ok = False
            continue
        unit = info.parameter(pname).unit
        try:
            overrides[pname] = convert(f"{label}.{pname}", pvalue, unit if unit in UNITS else "1")
        except InputError as exc:
            problems.append(str(exc))
            ok = False
    if not ok:
        return None
    from .mechanics.materials import make_material

    try:
        material = make_material(set_name, overrides)
    except InputError as exc:
        problems.append(f"{label}: {exc}")
        return None
    return {"set": set_name, **material.parameters}


_LEN, _STRESS = "cm", "N/cm^2"
SECTIONS: Dict[str, Section] = {s.name: s for s in [
    Section("study", "what to run", required=True, keys=(
        Key("kind", "str", "the study kind (myoscale run --describe lists them)"),
        Key("name", "str", "a name for the run (recorded in the summary)", default=None),
        Key("description", "str", "free text (recorded in the summary)", default=None),
    )),
    Section("model", "the geometry and its nodes: a box of grid nodes, a synthetic phantom or image files",
            selector="source", required=True, keys=(
        Key("source", "choice", "where the model comes from", choices=("box", "phantom", "image")),
        Key("shape", "int", "nodes per axis (box) / voxels per axis (phantom)", length=3, minimum=1,
            only=("box", "phantom")),
        Key("spacing", "quantity", "node (voxel) spacing per axis; one value for all three", unit=_LEN, length=3,
            broadcast=True, above=0, only=("box", "phantom"), default=None),
        Key("dilation", "quantity", "RK support size in node spacings (SPEC.md §7.1)", default=1.5, above=1.0),
        Key("tissue", "choice", "the tissue of every node of the box", default="muscle",
            choices=tuple(t for t in TISSUES if t not in NON_NODE_TISSUES), only=("box",)),
        Key("fibre_direction", "quantity", "the fibre direction of every node of the box (normalised)",
            length=3, default=[0.0, 0.0, 1.0], only=("box",)),
        Key("seed", "int", "seed of the phantom's generator", default=0, minimum=0, only=("phantom",)),
        Key("labels", "path", "label volume (NIfTI, DICOM folder, TIFF/PNG stack, .mat, .npy/.npz)",
            only=("image",)),
        Key("image_spacing", "quantity", "voxel spacing overriding the file header's", unit=_LEN, length=3,
            broadcast=True, above=0, default=None, only=("image",)),
        Key("fibres", "path", "fibre field: a vector volume (nx, ny, nz, 3) or a DTI tensor volume",
            default=None, only=("image",)),
        Key("fibres_kind", "choice", "what the fibres file holds", default="vectors", choices=("vectors", "tensor"),
            only=("image",)),
        Key("fibres_frame", "choice", "frame of the fibre directions: 'voxel' (the image axes, as FSL's dtifit), "
            "'scanner' (the header affine's) or 'auto' (only for axis-aligned headers, where both coincide; an "
            "oblique header then needs one of the two)", default="auto", choices=("auto", "voxel", "scanner"),
            only=("image",)),
    )),
    Section("tissues", "label -> tissue of the label volume (phantom and image sources; the phantom brings "
            "its own table, entries here replace its rows)", kind="map", entry=_tissue_entry,
            entry_doc='"<label>" = "<tissue>", tissue one of ' + ", ".join(TISSUES)),
    Section("materials", "the material of each node tissue", kind="map", required=True, entry=_material_entry,
            entry_doc='<tissue> = "<set or law>" or [materials.<tissue>] set = "...", <parameter> = value '
                      "(in the parameter's unit, or a string with a unit); myoscale parameters lists sets and laws"),
    Section("boundary", "boundary conditions on named node sets (penalty, SPEC.md §8)", kind="array", keys=(
        Key("set", "str", "the node set: box: bottom, top (= z_min, z_max), x_min, x_max, y_min, y_max; voxel "
                          "models: top, bottom, bone, surface:<tissue>"),
        Key("type", "choice", "fixed: u = 0; held: the listed components = 0 (e.g. 'xy' next to bone, "
                              "SPEC.md §9.1); displacement: the listed components = value at full load",
            choices=("fixed", "held", "displacement")),
        Key("components", "str", "components (letters of xyz) for held and displacement", default=None),
        Key("value", "quantity", "displacement at full load (displacement only)", unit=_LEN, length=3,
            default=None),
        Key("name", "str", "the name of the reactions (default: the set's name)", default=None),
    )),
    Section("activation", "muscle activation, ramped linearly with the load factor to its full value", keys=(
        Key("alpha", "quantity", "full-load activation of the activated tissues", default=0.0, minimum=0.0,
            maximum=1.0),
        Key("tissues", "strings", "the activated tissues", default=["muscle"]),
    )),
    Section("solver", "Newton with load stepping (SPEC.md §8; myoscale.mechanics.NewtonOptions)", keys=(
        Key("load_steps", "int", "load steps", default=8, minimum=1, maximum=100000),
        Key("max_iterations", "int", "Newton iterations per step", default=25, minimum=1, maximum=10000),
        Key("tol_R", "quantity", "residual tolerance (relative)", default=1e-8, above=0.0),
        Key("tol_u", "quantity", "increment tolerance (relative)", default=1e-10, above=0.0),
        Key("max_cutbacks", "int", "step halvings allowed", default=5, minimum=0, maximum=60),
        Key("penalty", "quantity", "penalty beta (default 1e3 E_max / s)", unit="N/cm^3", default=None, above=0.0),
        Key("linear_solver", "choice", "sparse solver", default="auto",
            choices=("auto", "cholmod", "ldlt", "umfpack", "krylov")),
        Key("line_search", "choice", "Newton line search", default="safeguard", choices=("safeguard", "slope", "off")),
        Key("threads", "int", "threads (0: all cores)", default=0, minimum=0),
    )),
    Section("output", "what is written into the results folder (the resolved config.toml and manifest.json "
            "always; manifest last)", keys=(
        Key("reactions", "bool", "reactions.csv and reactions.json: the reaction force of every condition "
                                 "after every load step (N)", default=True),
        Key("vtk", "bool", "final.vtu: the final state on the voxels (displacement, stress, labels, fibres)",
            default=True),
        Key("series", "bool", "a .pvd series of every load step (state_00000.vtu, ...)", default=False),
    )),
    # -- study kind "rve" (myoscale.studies.rve; SPEC.md §10): the RVE studies and their Dask sweep
    Section("rve", "an RVE study of SPEC.md §10 on the honeycomb RVE (§9.4), one case per curve", keys=(
        Key("study", "choice", "ct_stiffness (soft/medium/stiff), sigma_max (20/30/40), ct_thickness (thin/medium/"
            "thick), ageing (Table 6-3 young/medium/old): two-step force curves; compression: eq 6.11 cases 1, 2 "
            "with the eq 6.7 and the asymmetric CT", choices=("ct_stiffness", "sigma_max", "ct_thickness", "ageing",
                                                             "compression")),
        Key("n", "int", "honeycomb pixels per side (SPEC.md §9.4 default 81)", default=81, minimum=4, maximum=4096),
        Key("n_layers", "int", "layers of the extrusion along e3", default=8, minimum=2, maximum=4096),
        Key("seed", "int", "seed of the honeycomb", default=0, minimum=0),
        Key("stretch_min", "quantity", "lowest stretch (two-step: 0.9; compression: 0.85)", default=0.9, above=0.0),
        Key("stretch_max", "quantity", "highest stretch of the two-step loading", default=1.25, above=0.0),
        Key("stretch_step", "quantity", "stretch increment (SPEC.md §10: 0.01)", default=0.01, above=0.0),
        Key("activation_steps", "int", "load steps of step 1 (alpha 0 -> 1)", default=8, minimum=1, maximum=10000),
        Key("tol_R", "quantity", "Newton residual tolerance (relative)", default=1e-8, above=0.0),
        Key("plots", "bool", "write the figures (PNG) of the study", default=True),
    )),
    Section("sweep", "how the cases of a study run: Dask (dask.distributed) or serially", keys=(
        Key("scheduler", "str", "a Dask scheduler address (tcp://host:8786); empty: a local cluster of "
            "'workers' processes, one thread each", default=""),
        Key("workers", "int", "local Dask workers (0: serial, no Dask)", default=2, minimum=0, maximum=1024),
    )),
    # ---- study kind "pipeline" (myoscale.studies.pipeline; SPEC.md §11, the coupled chain) ----
    Section("excitation", "3D FitzHugh-Nagumo in the muscle (SPEC.md §1.5: RK-Galerkin, lumped mass, forward "
            "Euler) and the §2.1 detector that turns V at every node into calcium pulse times", keys=(
        Key("fhn_set", "choice", "FHN parameter set (S3: t in ms, x in cm)", default="S3", choices=("S1", "S2", "S3")),
        Key("conductivity", "quantity", "D_loc = diag(d11, d22, d33) in the fibre frame (§1.5 [A])", length=3,
            default=[1.0, 0.1, 0.1], above=0.0),
        Key("dt", "quantity", "explicit step (default min(dt_max, 0.9 dt_c)); above the bound dt_c it is refused",
            unit="ms", default=None, above=0.0),
        Key("dt_max", "quantity", "cap of the automatic step (§1.5: 0.003 ms)", unit="ms", default=0.003, above=0.0),
        Key("stimulus_current", "quantity", "Is per event in the zone (§1.5 [A] Is_muscle)", default=-20.0),
        Key("stimulus_duration", "quantity", "Ts per event", unit="ms", default=1.0, above=0.0),
        Key("threshold", "quantity", "V_th: a pulse time is a downward crossing of it (§2.1)", default=0.0),
        Key("rearm_level", "quantity", "V_re: the detector re-arms above it (§2.1)", default=0.5),
        Key("checkpoint_every", "int", "excitation steps between checkpoints", default=4096, minimum=1),
    )),
    Section("stimulation", "standalone stimulus (§11 step 3): the slab |y - junction_y| <= radius fires at "
            "t_i = k T_int, t_i < stop, for each interval T_int", keys=(
        Key("junction_y", "quantity", "the junction plane's coordinate along junction_axis (§1.5: y = 12 cm)",
            unit=_LEN, default=12.0),
        Key("junction_axis", "choice", "the fibre axis: the junction plane is perpendicular to it (§11: y)",
            default="y", choices=("x", "y", "z")),
        Key("radius", "quantity", "zone half-width r_s (§1.5: 0.5 cm)", unit=_LEN, default=0.5, above=0.0),
        Key("intervals", "quantity", "stimulation intervals T_int (§11 step 7)", unit="ms", length=0,
            default=[5.0, 10.0, 15.0], above=0.0),
        Key("stop", "quantity", "stimuli at t_i < stop", unit="ms", default=40.0, above=0.0),
        Key("t_end", "quantity", "end of the run", unit="ms", default=60.0, above=0.0),
    )),
    Section("calcium", "calcium and activation per node (§3, §3.4)", keys=(
        Key("set", "choice", "calcium parameter set (§8.5: pipeline)", default="pipeline", choices=("pipeline", "rat")),
        Key("time_scale", "quantity", "s_c: t_calcium[s] = s_c t[ms] (§3.4)", default=1e-3, above=0.0),
        Key("dt", "quantity", "the calcium ODE's own step (§3.4: 0.003 ms)", unit="ms", default=0.003, above=0.0),
    )),
    Section("mechanics", "quasi-static mechanics at the output times with per-node activation (§11 step 6)", keys=(
        Key("output_interval", "quantity", "time between output-time solves (§11: 0.3 ms)", unit="ms", default=0.3,
            above=0.0),
        Key("fixed", "strings", "fixed planes (box node sets: y_min, y_max, x_min, ...)", default=["y_min", "y_max"]),
        Key("force_plane", "str", "the plane whose reaction (fibre component) is F(t)", default="y_max"),
        Key("force_axis", "choice", "the reaction component that is F(t): the fibre axis (§11: y; must be "
            "stimulation.junction_axis and the force plane's normal)", default="y", choices=("x", "y", "z")),
        Key("checkpoint_every", "int", "output times between mechanics checkpoints (saved during the one sequence "
            "of an interval, which keeps its factor; a resumed run solves at most this many again)", default=20,
            minimum=1),
        Key("blas_threads", "int", "OpenBLAS threads during the mechanics (0: the library's own, all cores; 1: "
            "the factor's triangular solves in GMRES stay on the calling thread, see MechanicsModel.sequence)",
            default=0, minimum=0),
        Key("apply_precision", "choice", "the reused factor of the projected tangent inside GMRES (method "
            "newton_krylov, >= 4096 nodes): 'double' the factor itself; 'single' a float32 copy (the Newton and "
            "GMRES residuals stay double; at the 3D-1 size 0.043 against 0.052 s CPU an apply, but 36 % more GMRES "
            "iterations: no faster, loaded machine)", default="double", choices=("double", "single")),
    )),
    Section("probes", "points (cm) where V, [Ca] and alpha are recorded and plotted (the nearest node)",
            kind="array", keys=(
        Key("point", "quantity", "the probe point", unit=_LEN, length=3),
        Key("name", "str", "its name in the outputs (default p<index>)", default=None),
    )),
    Section("recording", "what the pipeline writes besides force.csv/json, probes.csv, timing.json and the "
            "stage files", keys=(
        Key("vtk", "bool", "VTK series (pipeline_T<interval>.pvd) of V, [Ca], alpha, displacement and stress",
            default=True),
        Key("vtk_every", "int", "output times between VTK frames", default=10, minimum=1),
        Key("figures", "bool", "PNG figures (rate coding, probes, arrival map)", default=True),
    )),
    # -- the nerve stage of the pipeline (issue 19 round 4; myoscale.coupling.nerve_events, SPEC.md §11 steps 1-2)
    Section("nerve", "the neural tree (§11 steps 1-2): none = the standalone slab stimulus; grown = a §2.2 tree "
            "serving every muscle node, its root stimulated at t_S1 = 10 t_i (S1 units, FTCS §1.4), each "
            "ending's NMJ events (§2.1) stimulating the zone of radius stimulation.radius around its point on "
            "the plane y = stimulation.junction_y", selector="kind", keys=(
        Key("kind", "choice", "none (slab stimulus) or grown (a §2.2 tree)", default="none", choices=("none", "grown")),
        Key("seed", "int", "seed of the growth (numpy default_rng)", default=0, minimum=0, only=("grown",)),
        Key("root", "quantity", "root position r0 (default: the middle of the top face z = z_max at y = "
            "junction_y)", unit=_LEN, length=3, default=None, only=("grown",)),
        Key("direction", "quantity", "initial direction (default [0, 0, -1]: into the muscle from the top)",
            length=3, default=None, only=("grown",)),
        Key("segment_length", "quantity", "segment length l (§2.2: 10 dx)", unit=_LEN, default=1.0, above=0.0,
            only=("grown",)),
        Key("theta_max", "quantity", "branching-angle limit, degrees (§2.2)", default=60.0, above=0.0,
            maximum=180.0, only=("grown",)),
        Key("n_end", "int", "maximum muscle nodes served per ending (§2.2)", default=1, minimum=1,
            only=("grown",)),
        Key("areas", "choice", "branch areas: matched (children's areas sum to the parent's at every branching; "
            "cable_tree.area_matched) or unit (§1.4's A_b = 1: a dense tree blocks at its junctions)",
            default="matched", choices=("matched", "unit"), only=("grown",)),
        Key("dx", "quantity", "tree resampling spacing (§1.4: 0.1)", unit=_LEN, default=0.1, above=0.0,
            only=("grown",)),
        Key("dt", "quantity", "FTCS step in S1 units (default min(dt_max, 0.9 x the tree's bound); above the "
            "bound it is refused)", default=None, above=0.0, only=("grown",)),
        Key("dt_max", "quantity", "cap of the automatic step, S1 units (§1.4: 0.004)", default=0.004, above=0.0,
            only=("grown",)),
        Key("junction_area", "quantity", "A of the junction equation 8.3 (§1.4: 0.1)", default=0.1, above=0.0,
            only=("grown",)),
        Key("stimulus_current", "quantity", "Is at the root, S1 units (§11: -100)", default=-100.0,
            only=("grown",)),
        Key("stimulus_duration", "quantity", "Ts at the root, S1 units (§11: 0.5)", default=0.5, above=0.0,
            only=("grown",)),
        Key("threshold", "quantity", "NMJ V_th (§2.1)", default=0.0, only=("grown",)),
        Key("rearm_level", "quantity", "NMJ V_re (§2.1)", default=0.5, only=("grown",)),
    )),
    # -- motor units in the pipeline (issue 19 round 5; myoscale.motor_units, SPEC.md §4, Fuglevand 1993)
    Section("motor_units", "motor units (count > 0): nodes grouped into §4 units (fibre counts y_i, randomly "
            "interleaved territories), each firing its own Fuglevand train at a constant drive; one run per "
            "drive level instead of the stimulation intervals; a node's pulses = its unit's spikes + its "
            "conduction latency from the junction (one stimulus, see studies.pipeline)", keys=(
        Key("count", "int", "number of motor units n (0: no motor units, the §11 interval runs)", default=0,
            minimum=0, maximum=10000),
        Key("drive", "quantity", "excitation levels E (Fuglevand drive units; unit i is recruited at "
            "E >= RTE_i = exp(ln(RR) i/n)), one run each", length=0, default=[5.0, 15.0, 30.0], minimum=0.0),
        Key("recruitment_range", "quantity", "RR = RTE_n / RTE_1 (Fuglevand: 30)", default=30.0, above=1.0),
        Key("fibre_ratio", "quantity", "R = y_n / y_1 of §4 (MU-1: 100)", default=100.0, minimum=1.0),
        Key("cv", "quantity", "coefficient of variation of the inter-spike intervals (Fuglevand: 0.2; 0 = "
            "deterministic; < 1/3)", default=0.2, minimum=0.0, maximum=0.33),
        Key("seed", "int", "seed of the node assignment and of the spike trains", default=0, minimum=0),
        Key("latency_window", "quantity", "length of the one-stimulus excitation run that gives each node's "
            "latency (every node must fire in it)", unit="ms", default=10.0, above=0.0),
    )),
    # ---- end of study kind "pipeline" ----
    # -- the image-based continuum studies (issue 18; myoscale.studies.image_studies, SPEC.md §9.1-9.2)
    Section("tendon", "IMG-1: the voxel tendon cylinder stretched axially (SPEC.md §9.2)", keys=(
        Key("radius", "quantity", "cylinder radius", unit=_LEN, default=0.5, above=0.0),
        Key("length", "quantity", "cylinder length (the boundary nodes are the end voxels' centres: the "
            "stretched length is length - s_z)", unit=_LEN, default=19.0, above=0.0),
        Key("spacing", "quantity", "voxel spacing (s_x = s_y)", unit=_LEN, length=3, broadcast=True, above=0.0,
            default=[0.1, 0.1, 0.5]),
        Key("stretch", "quantity", "axial displacement of the top slice at full load", unit=_LEN, default=2.0,
            above=0.0),
    )),
    Section("isometric", "SPEC.md §9.1 isometric conditions: top and bottom slices fixed, bone contact on "
            "rollers", keys=(
        Key("rollers", "bool", "hold x and y at the nodes next to bone (the model must have bone contact)",
            default=True),
    )),
    Section("stiffness", "IMG-3: aponeurosis stiffness scaling (SPEC.md §9.2)", keys=(
        Key("scales", "quantity", "the scales s of C10, C20, C30, K of the scaled tissue, increasing",
            length=4, default=[0.1, 1.0, 10.0, 100.0], above=0.0),
        Key("tissue", "choice", "the scaled tissue", default="aponeurosis",
            choices=tuple(t for t in TISSUES if t not in NON_NODE_TISSUES + ("muscle", "fat"))),
        Key("fat_factor", "quantity", "fat = fat_factor x the unscaled parameters of the scaled tissue",
            default=0.1, above=0.0),
        # H18b (issue 18, IMG-3): the phantom's distal part (calf_phantom's distal option)
        Key("phantom_distal", "choice", "model.source = 'phantom': fat around the narrow tendon below the belly "
            "('fat', the phantom's default) or tendon filling the belly's outline there ('tendon': the force "
            "path aponeurosis -> tendon in series)", default="fat", choices=("fat", "tendon")),
    )),
    Section("convergence", "IMG-2: in-plane resolution convergence (SPEC.md §9.2)", keys=(
        Key("refine", "int", "every voxel split refine x refine in plane for the fine model", default=2,
            minimum=2, maximum=8),
    )),
]}



# ------------------------------------------------------------------------------------ the config
@dataclass
class Config(Mapping):
    """A validated, fully resolved configuration: section -> values (SPEC.md §0 units)."""

    values: Dict[str, Any]
    path: Optional[str] = None
    sections: Tuple[str, ...] = field(default=())

    @property
    def kind(self) -> str:
        return self.values["study"]["kind"]

    def __getitem__(self, name):
        return self.values[name]

    def __iter__(self):
        return iter(self.values)

    def __len__(self):
        return len(self.values)

    def to_toml(self) -> str:
        head = "# myoscale config, fully resolved (defaults filled in; lengths cm, times ms, stresses N/cm^2)\n"
        return head + dumps_toml(self.values)

    def to_json(self) -> str:
        return json.dumps(self.values, indent=2) + "\n"


def parse_config(doc, *, base_dir: Optional[str] = None, source: str = "config", sections=None) -> Config:
    """Validate a parsed config (a mapping, or TOML text) and resolve it.

    sections: the section names the study kind uses (default: the kind's, from myoscale.runner).
    Raises ConfigError listing every problem.
    """
    if isinstance(doc, str):
        doc = _loads(doc, source)
    if not isinstance(doc, Mapping):
        raise ConfigError([f"a config must be a table of sections, got {type(doc).__name__}"], source)
    base_dir = os.path.abspath(base_dir or os.getcwd())
    problems: List[str] = []
    kind = doc.get("study", {}).get("kind") if isinstance(doc.get("study"), Mapping) else None
    check = None
    if sections is None:
        from .runner import study_kinds

        kinds = study_kinds()
        if kind is None:
            raise ConfigError([f"study.kind is required: one of {', '.join(kinds)}"], source)
        if kind not in kinds:
            close = difflib.get_close_matches(str(kind), list(kinds), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError([f"study.kind = {kind!r} is not a study kind{hint}; kinds: {', '.join(kinds)}"], source)
        sections, check = kinds[kind].sections, kinds[kind].check
    names = ("study",) + tuple(s for s in sections if s != "study")
    for name in doc:
        if name not in names:
            problems.append(_unknown(name, name, list(names)).replace("unknown key", "unknown section"))
    values: Dict[str, Any] = {}
    for name in names:
        section = SECTIONS[name]
        if name not in doc:
            if section.required:
                problems.append(f"section [{name}] is required ({section.doc})")
                continue
            doc_part = [] if section.kind == "array" else {}
        else:
            doc_part = doc[name]
        values[name] = _section(section, doc_part, base_dir, problems)
    if not problems and check is not None:
        check(values, problems)
    if problems:
        raise ConfigError(problems, source)
    return Config(values, None, names)


def _loads(text: str, source: str) -> dict:
    try:
        import tomllib  # Python >= 3.11
    except ImportError:  # pragma: no cover - Python 3.8-3.10
        try:
            import tomli as tomllib
        except ImportError:
            raise InputError("reading TOML needs Python >= 3.11 or the tomli package") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([f"not valid TOML: {exc}"], source) from None


def load_config(path, *, sections=None) -> Config:
    """Read, validate and resolve a TOML config file (see the module docstring)."""
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise InputError(f"path must be a config file path, got {path!r}")
    path = os.path.abspath(os.fspath(path))
    if not os.path.isfile(path):
        raise InputError(f"config file {path!r} does not exist" if not os.path.exists(path)
                         else f"config path {path!r} is not a file")
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(["not a UTF-8 text file (a TOML config is text)"], path) from None
    except OSError as exc:
        raise InputError(f"cannot read config file {path!r}: {exc.strerror or exc}") from None
    cfg = parse_config(text, base_dir=os.path.dirname(path), source=path, sections=sections)
    cfg.path = path
    return cfg


# ---------------------------------------------------------------------------------- TOML writer
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _tkey(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _tvalue(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise InputError(f"cannot write the non-finite number {v} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_tvalue(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_tkey(k)} = {_tvalue(x)}" for k, x in v.items() if x is not None) + "}"
    raise InputError(f"cannot write a {type(v).__name__} to TOML")


def dumps_toml(doc: Mapping, _prefix: str = "") -> str:
    """A TOML document of nested mappings, lists (of tables: [[arrays]]) and scalars; None is left out."""
    lines, tables = [], []
    for k, v in doc.items():
        if v is None:
            continue
        if isinstance(v, Mapping):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            tables.append((k, v))
        else:
            lines.append(f"{_tkey(k)} = {_tvalue(v)}")
    out = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = _prefix + _tkey(k)
        if isinstance(v, Mapping):
            body = dumps_toml(v, name + ".")
            out += f"\n[{name}]\n" + body
        else:
            for item in v:
                out += f"\n[[{name}]]\n" + dumps_toml(item, name + ".")
    return out


# ------------------------------------------------------------------------------------ describe
def describe(kind: Optional[str] = None) -> str:
    """The sections and keys (type, unit, default, range, doc) of a study kind, or of all sections."""
    from .runner import study_kinds

    kinds = study_kinds()
    if kind is not None and kind not in kinds:
        raise InputError(f"kind = {kind!r} is not a study kind; kinds: {', '.join(kinds)}")
    names = ("study",) + tuple(s for s in kinds[kind].sections if s != "study") if kind else tuple(SECTIONS)
    out = []
    if kind:
        out.append(f"study kind {kind}: {kinds[kind].doc}")
    else:
        out.append("study kinds: " + ", ".join(f"{k} ({v.doc})" for k, v in kinds.items()))
    for name in names:
        s = SECTIONS[name]
        header = f"[[{name}]]" if s.kind == "array" else f"[{name}]"
        out.append(f"\n{header}  {s.doc}" + ("  (required)" if s.required else ""))
        if s.kind == "map":
            out.append(f"  {s.entry_doc}")
        for k in s.keys:
            default = "required" if k.default is REQUIRED else "-" if k.default is None else json.dumps(k.default)
            unit = "" if k.kind != "quantity" or k.unit == "1" else k.unit
            rng = k.range_text()
            only = f" ({s.selector} = {' or '.join(k.only)})" if k.only else ""
            out.append(f"  {k.name:<16} {k.type_text():<22} {unit:<8} default {default}"
                       + (f"; {rng}" if rng else "") + only)
            out.append(f"      {k.doc}")
    dims: Dict[str, List[str]] = {}
    for u, (d, _) in UNITS.items():
        dims.setdefault(d, []).append(u)
    out.append("\nunits: a number is in the key's unit; a string \"<number> <unit>\" is converted:")
    out.extend(f"  {d}: {', '.join(us)}" for d, us in dims.items())
    return "\n".join(out)
