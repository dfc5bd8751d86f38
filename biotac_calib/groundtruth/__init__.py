"""Ground truth from the probe rig (thesis 3.3): contact point and force in the BioTac frame.

Two AprilTags (on the BioTac and on the probe) seen by a camera and an F/T sensor carrying the
probe give, per tactile sample, the true contact on the skin and the force the probe applies.

Modules: ``rig`` (rig file, transforms; frame conventions), ``align`` (interpolation of the tag
and wrench streams to the tactile stamps), ``presses`` (press segmentation, F/T tare),
``truth`` (``ground_truth``: the per-sample computation). Tag poses detected in camera images
live in ``biotac_calib.ingest.tags`` (only ingest opens recordings); its names are re-exported
here on first use, so that importing this package does not import OpenCV.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from biotac_calib.groundtruth.align import Aligned, interpolate_poses, interpolate_vectors, median_period_ns
from biotac_calib.groundtruth.presses import Press, segment_presses, wrench_bias
from biotac_calib.groundtruth.rig import (
    QUATERNION_TOLERANCE,
    RIG_DECIMALS,
    RIG_KEYS,
    Rig,
    Transform,
    load_rig,
    rig_from_dict,
    rig_to_dict,
    rig_yaml_text,
    transform_from_dict,
)
from biotac_calib.groundtruth.truth import BoolArray, FloatArray, IntArray, RigStreams, Truth, ground_truth

if TYPE_CHECKING:
    from biotac_calib.ingest.tags import (
        TAG_FAMILIES,
        detect_tags,
        tag_poses_from_camera,
        tag_poses_from_images,
    )

_FROM_TAGS = ("TAG_FAMILIES", "detect_tags", "tag_poses_from_camera", "tag_poses_from_images")

__all__ = [
    "QUATERNION_TOLERANCE",
    "RIG_DECIMALS",
    "RIG_KEYS",
    "TAG_FAMILIES",
    "Aligned",
    "BoolArray",
    "FloatArray",
    "IntArray",
    "Press",
    "Rig",
    "RigStreams",
    "Transform",
    "Truth",
    "detect_tags",
    "ground_truth",
    "interpolate_poses",
    "interpolate_vectors",
    "load_rig",
    "median_period_ns",
    "rig_from_dict",
    "rig_to_dict",
    "rig_yaml_text",
    "segment_presses",
    "tag_poses_from_camera",
    "tag_poses_from_images",
    "transform_from_dict",
    "wrench_bias",
]


def __getattr__(name: str) -> Any:
    # The camera functions stay importable from here (their old home) without making every
    # importer of the ground truth pay for the image-reading modules.
    if name in _FROM_TAGS:
        from biotac_calib.ingest import tags

        return getattr(tags, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_FROM_TAGS))
