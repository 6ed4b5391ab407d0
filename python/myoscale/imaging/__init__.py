"""Image input of the image-based models (SPEC.md §9; issue #13).

Submodules: :mod:`.volume` (ImageVolume, frames, crop/down-sample/resample), :mod:`.io`
(readers), :mod:`.tissues` (label -> tissue table), :mod:`.dti` (fibre fields),
:mod:`.segmentation` (Chan-Vese, extrusion), :mod:`.phantoms` (calf phantom, honeycomb).
"""
from .volume import ImageVolume, crop, downsample, resample_like, to_voxel_frame  # noqa: F401
from .io import read_roi_labels, read_volume  # noqa: F401
from .tissues import TISSUES, TissueTable  # noqa: F401
from .dti import fibres_from_dwi, fibres_from_tensor, fibres_from_vectors, smooth_directions  # noqa: F401
from .phantoms import calf_phantom, honeycomb  # noqa: F401
from . import phantoms as phantom  # noqa: F401  (the contract's spelling: imaging.phantom.calf_phantom)

__all__ = ["ImageVolume", "read_volume", "read_roi_labels", "to_voxel_frame", "crop", "downsample", "resample_like",
           "TissueTable", "TISSUES", "fibres_from_tensor", "fibres_from_vectors", "fibres_from_dwi",
           "smooth_directions", "calf_phantom", "honeycomb"]
