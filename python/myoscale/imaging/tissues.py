"""Label -> tissue table of an image-based model (SPEC.md §9.1).

A :class:`TissueTable` maps each integer label of a label volume to one tissue
of :data:`TISSUES` and the material set (a named set of
:func:`myoscale.mechanics.list_named_sets`) its nodes use. SPEC.md §9.1: every
voxel that is neither background nor bone becomes a node; bone voxels are not
nodes (they give the roller boundary).

    table = TissueTable({0: "background", 1: "muscle", 2: ("aponeurosis", "ct_stiff"), 5: "bone"})
    table.check(labels)                 # refuses labels the table does not know, listing them
    mask = table.mask(labels, "muscle") # bool (nx, ny, nz); refuses an empty selection
    VoxelModel(labels.data, labels.spacing, table.node_tissues(), ...)
"""
from __future__ import annotations

from typing import Dict, Mapping, Optional, Tuple

import numpy as np

from ..errors import InputError

__all__ = ["TissueTable", "TISSUES", "DEFAULT_MATERIALS"]

#: The tissues an image model knows.
TISSUES = ("muscle", "aponeurosis", "tendon", "connective", "fat", "bone", "background")

#: Material set of each tissue when the table does not give one (None: the tissue has no
#: nodes, or - fat - no set of its own: give one before building mechanics).
DEFAULT_MATERIALS: Dict[str, Optional[str]] = {
    "muscle": "blemker_muscle",      # SPEC.md §6.3, Table 3-1 matrix + Blemker fibre
    "aponeurosis": "ct_medium",      # §9.2 IMG-3: aponeurosis = IMCT parameters
    "tendon": "tendon",              # Table 3-2
    "connective": "ct_medium",       # Table 6-1
    "fat": None,                     # §9.2: 0.1 x the CT parameters: a user-built set
    "bone": None,                    # not nodes
    "background": None,              # not nodes
}
_NOT_NODES = ("bone", "background")


class TissueTable:
    """label -> (tissue, material set).

    ``entries``: mapping label (int) -> tissue name, or -> (tissue name, material
    set name or None). Tissues are those of :data:`TISSUES`; a material set must
    be a named set of :mod:`myoscale.mechanics` (checked), default
    :data:`DEFAULT_MATERIALS`.
    """

    def __init__(self, entries: Mapping):
        if not isinstance(entries, Mapping) or not entries:
            raise InputError(f"entries must be a non-empty mapping label -> tissue, got {entries!r}")
        self._tissue: Dict[int, str] = {}
        self._material: Dict[int, Optional[str]] = {}
        known_sets = None
        for label, value in entries.items():
            if isinstance(label, (bool, np.bool_)) or not isinstance(label, (int, np.integer)):
                raise InputError(f"entries: label {label!r} must be an integer")
            if isinstance(value, str):
                tissue, material = value, DEFAULT_MATERIALS.get(value)
            elif isinstance(value, tuple) and len(value) == 2:
                tissue, material = value
            else:
                raise InputError(f"entries[{label}] must be a tissue name or (tissue, material set), got {value!r}")
            if tissue not in TISSUES:
                raise InputError(f"entries[{label}]: unknown tissue {tissue!r}; tissues are {', '.join(TISSUES)}")
            if material is not None:
                if not isinstance(material, str):
                    raise InputError(f"entries[{label}]: material set must be a name, got {material!r}")
                if known_sets is None:
                    from ..mechanics import list_named_sets

                    known_sets = list_named_sets()
                if material not in known_sets:
                    raise InputError(f"entries[{label}]: unknown material set {material!r}; known sets: "
                                     f"{', '.join(known_sets)}")
            self._tissue[int(label)] = tissue
            self._material[int(label)] = material

    def __repr__(self) -> str:
        rows = ", ".join(f"{k}: ({t!r}, {self._material[k]!r})" for k, t in sorted(self._tissue.items()))
        return f"TissueTable({{{rows}}})"

    @property
    def tissues(self) -> Dict[int, str]:
        """label -> tissue name of every label (a copy)."""
        return dict(sorted(self._tissue.items()))

    @property
    def labels(self) -> Tuple[int, ...]:
        """The labels of the table, sorted."""
        return tuple(sorted(self._tissue))

    def tissue(self, label) -> str:
        """The tissue of one label."""
        return self._tissue[self._known(label)]

    def material(self, label) -> Optional[str]:
        """The material set of one label (None: not a node, or not set)."""
        return self._material[self._known(label)]

    def _known(self, label) -> int:
        if isinstance(label, (bool, np.bool_)) or not isinstance(label, (int, np.integer)):
            raise InputError(f"label must be an integer, got {label!r}")
        if int(label) not in self._tissue:
            raise InputError(f"label {label} is not in the tissue table (labels {list(self.labels)})")
        return int(label)

    def labels_of(self, *tissues: str) -> Tuple[int, ...]:
        """Labels of the given tissues; refuses unknown tissue names and tissues no label maps to."""
        if not tissues:
            raise InputError("tissues: give at least one tissue name")
        out = []
        for t in tissues:
            if t not in TISSUES:
                raise InputError(f"tissues: unknown tissue {t!r}; tissues are {', '.join(TISSUES)}")
            ls = [k for k, v in self._tissue.items() if v == t]
            if not ls:
                raise InputError(f"tissues: no label of the table is {t!r} (the table has "
                                 f"{', '.join(sorted(set(self._tissue.values())))})")
            out += ls
        return tuple(sorted(out))

    def check(self, labels) -> np.ndarray:
        """The label array of ``labels`` (an ImageVolume or an integer array), after
        refusing labels the table does not know (their values and counts listed)."""
        a = _label_array(labels)
        if a.dtype.kind in "bu" and a.dtype.itemsize <= 2:   # small unsigned labels: one counting pass
            counts = np.bincount(a.ravel())
            values = np.flatnonzero(counts)
            counts = counts[values]
        else:
            values, counts = np.unique(a, return_counts=True)
        unknown = [(int(v), int(c)) for v, c in zip(values, counts) if int(v) not in self._tissue]
        if unknown:
            listed = ", ".join(f"{v} ({c} voxels)" for v, c in unknown[:20])
            raise InputError(f"labels: {len(unknown)} label value(s) not in the tissue table: {listed}"
                             f"{' ...' if len(unknown) > 20 else ''}; table labels are {list(self.labels)}")
        return a

    def mask(self, labels, *tissues: str) -> np.ndarray:
        """Boolean (nx, ny, nz) mask of the voxels of the given tissues; refuses an empty selection."""
        a = self.check(labels)
        sel = self.labels_of(*tissues)
        if a.dtype.kind in "bu" and a.dtype.itemsize <= 2:   # a lookup table instead of a sort
            lut = np.zeros(int(a.max(initial=0)) + 1, dtype=bool)
            lut[[s for s in sel if s <= a.max(initial=0) and s >= 0]] = True
            m = lut[a]
        else:
            m = np.isin(a, sel)
        if not m.any():
            raise InputError(f"tissues: the selection {', '.join(tissues)} (labels {list(sel)}) has no voxel "
                             "in the volume")
        return m

    def node_tissues(self) -> Dict[int, str]:
        """label -> tissue of the labels that become nodes (all but background and bone; SPEC.md §9.1)."""
        out = {k: v for k, v in self._tissue.items() if v not in _NOT_NODES}
        if not out:
            raise InputError("the tissue table has no node tissue (only background/bone)")
        return out

    def materials(self) -> Dict[int, Optional[str]]:
        """label -> material set name of the node labels."""
        return {k: self._material[k] for k in self.node_tissues()}

    def as_dict(self) -> Dict[int, Tuple[str, Optional[str]]]:
        """label -> (tissue, material set)."""
        return {k: (self._tissue[k], self._material[k]) for k in self.labels}


def _label_array(labels) -> np.ndarray:
    from .volume import ImageVolume

    a = labels.data if isinstance(labels, ImageVolume) else np.asarray(labels)
    if a.dtype.kind not in "biu":
        if a.dtype.kind == "f" and np.all(np.isfinite(a)) and np.all(a == np.rint(a)):
            a = a.astype(np.int64)
        else:
            raise InputError(f"labels must be integers, got dtype {a.dtype}")
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3:
        raise InputError(f"labels must be a (nx, ny, nz) volume, got shape {a.shape}")
    return a
