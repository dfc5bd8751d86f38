"""AprilTag poses from camera images, for recordings without recorded tag detections.

Tag frame convention of ``detect_tags``: OpenCV's, x right, y up, z out of the tag toward the
camera, origin at the tag centre; poses are ``T_cam_tag`` (metres, quaternions x, y, z, w).
OpenCV (``cv2``) is imported only when a detection runs.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import UsageError
from biotac_calib.ingest.images import FrameCounts, read_camera
from biotac_calib.ingest.recording import TagPoses
from biotac_calib.options import CameraTagOptions  # noqa: F401  (also re-exported)

FloatArray = npt.NDArray[np.float64]


_FAMILIES = {"16h5": "DICT_APRILTAG_16h5", "36h11": "DICT_APRILTAG_36h11"}
TAG_FAMILIES: tuple[str, ...] = tuple(_FAMILIES)
"""AprilTag families ``detect_tags`` knows."""


def _family_key(family: str) -> str:
    key = family.lower().removeprefix("dict_apriltag_").removeprefix("tag")
    if key not in _FAMILIES:
        raise UsageError(f"unknown AprilTag family {family!r}; choose one of "
                         f"{', '.join(TAG_FAMILIES)}")
    return key


def detect_tags(
    image: npt.NDArray[Any],
    *,
    camera_matrix: npt.ArrayLike,
    dist_coeffs: npt.ArrayLike | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
) -> list[tuple[int, FloatArray, FloatArray]]:
    """Detect AprilTags in an image and estimate their poses in the camera frame.

    OpenCV's aruco AprilTag dictionaries find the tags; ``cv2.solvePnP`` (IPPE square) gives the
    pose of each. The tag frame is OpenCV's: origin at the tag centre, x right, y up, z out of
    the tag toward the camera; ``tag_size_m`` is the side of the black square.

    Args:
        image: Grey (h x w) or BGR (h x w x 3) image, uint8.
        camera_matrix: 3 x 3 intrinsics K (``sensor_msgs/CameraInfo.k``).
        dist_coeffs: Distortion coefficients (``CameraInfo.d``), default none.
        tag_size_m: Tag side in metres, or per tag id (ids not listed are skipped).
        family: ``16h5`` or ``36h11``.

    Returns:
        ``(tag_id, translation_m (3), quaternion_xyzw (4))`` per detected tag, sorted by id.
    """
    import cv2
    from scipy.spatial.transform import Rotation

    key = _family_key(family)
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        img = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, _FAMILIES[key]))
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, params).detectMarkers(img)
    if ids is None:
        return []
    K = np.asarray(camera_matrix, dtype=np.float64).reshape(3, 3)
    D = np.zeros(5) if dist_coeffs is None else np.asarray(dist_coeffs, dtype=np.float64)
    found: list[tuple[int, FloatArray, FloatArray]] = []
    for c, tag in zip(corners, ids.ravel(), strict=True):
        size = (tag_size_m.get(int(tag)) if isinstance(tag_size_m, Mapping)
                else float(tag_size_m))
        if size is None:
            continue
        h = size / 2.0
        obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        ok, rvec, tvec = cv2.solvePnP(obj, c.reshape(4, 2).astype(np.float64), K, D,
                                      flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            continue
        q = Rotation.from_rotvec(rvec.ravel()).as_quat()
        found.append((int(tag), tvec.ravel().astype(np.float64), np.asarray(q, np.float64)))
    return sorted(found, key=lambda x: x[0])


def tag_poses_from_images(
    t_ns: npt.ArrayLike,
    images: Iterable[npt.NDArray[Any]],
    *,
    camera_matrix: npt.ArrayLike,
    dist_coeffs: npt.ArrayLike | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
    frame_id: str = "camera",
) -> dict[int, TagPoses]:
    """Run ``detect_tags`` on every image and collect the poses per tag id.

    Args:
        t_ns: Image stamps (one per image).
        images: The images, in the order of ``t_ns``.
        camera_matrix, dist_coeffs, tag_size_m, family: See ``detect_tags``.
        frame_id: Camera frame name of the result.
    """
    stamps = np.asarray(t_ns, dtype=np.int64)
    rows: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
    count = 0
    for k, img in enumerate(images):
        count += 1
        for tag, trans, quat in detect_tags(img, camera_matrix=camera_matrix,
                                            dist_coeffs=dist_coeffs, tag_size_m=tag_size_m,
                                            family=family):
            rows.setdefault(tag, []).append((int(stamps[k]), trans, quat))
    if count != stamps.size:
        raise ValueError(f"{stamps.size} stamps for {count} images")
    return {
        tag: TagPoses(tag_id=tag, frame_id=frame_id,
                      t_ns=np.array([r[0] for r in rs], dtype=np.int64),
                      translation_m=np.array([r[1] for r in rs]).reshape(-1, 3),
                      quaternion_xyzw=np.array([r[2] for r in rs]).reshape(-1, 4))
        for tag, rs in sorted(rows.items())
    }


def tag_poses_from_camera(
    paths: Sequence[Path | str],
    *,
    camera_info_topic: str,
    image_topic: str | None = None,
    tag_size_m: float | Mapping[int, float],
    family: str = "16h5",
    time_source: str = "header",
    msg_dirs: Sequence[Path] = (),
    counts: FrameCounts | None = None,
) -> dict[int, TagPoses]:
    """Detect the tags in a recording's camera images (no detections recorded).

    The frames and intrinsics come from ``biotac_calib.ingest.images.read_camera`` (one frame
    in memory at a time; a damaged frame is skipped and counted in ``counts``); each frame
    goes through ``detect_tags``.

    Raises:
        TopicError: The camera info or image topic is missing.
    """
    camera, frames = read_camera(paths, camera_info_topic=camera_info_topic, image_topic=image_topic,
                                 time_source=time_source, msg_dirs=msg_dirs, counts=counts)
    rows: dict[int, list[tuple[int, FloatArray, FloatArray]]] = {}
    for t_ns, img in frames:
        for tag, trans, quat in detect_tags(img, camera_matrix=camera.camera_matrix,
                                            dist_coeffs=camera.dist_coeffs, tag_size_m=tag_size_m,
                                            family=family):
            rows.setdefault(tag, []).append((t_ns, trans, quat))
    out: dict[int, TagPoses] = {}
    for tag, rs in sorted(rows.items()):
        rs.sort(key=lambda r: r[0])
        out[tag] = TagPoses(tag_id=tag, frame_id=camera.frame_id,
                            t_ns=np.array([r[0] for r in rs], dtype=np.int64),
                            translation_m=np.array([r[1] for r in rs]).reshape(-1, 3),
                            quaternion_xyzw=np.array([r[2] for r in rs]).reshape(-1, 4))
    return out
