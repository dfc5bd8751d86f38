"""Camera images and intrinsics from a recording, for tag detection where no detections exist.

Frames are read and decoded one at a time (a 30 Hz 720p stream is gigabytes: the raw bytes
are streamed message by message, never the topic at once), so ``read_camera`` returns the
camera description plus a lazy iterator of (t_ns, grey image). A frame that cannot be decoded
is skipped and counted (``FrameCounts``), like any other damaged message.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import RecordingError, TopicError, param
from biotac_calib.ingest.storage.containers import Source

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"


def decode_image(msg: Any, msgtype: str) -> npt.NDArray[np.uint8]:
    """A ``sensor_msgs/Image`` (mono8/16, bgr8, rgb8, bgra8, rgba8) or ``CompressedImage`` as grey.

    Raises:
        RecordingError: An encoding this tool cannot read.
    """
    import cv2

    data = np.asarray(msg.data, dtype=np.uint8)
    if msgtype.endswith("CompressedImage"):
        img = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise RecordingError(f"a CompressedImage ({msg.format}) cannot be decoded")
        return np.asarray(img, dtype=np.uint8)
    enc = str(msg.encoding).lower()
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    channels = {"mono8": 1, "8uc1": 1, "bgr8": 3, "rgb8": 3, "8uc3": 3, "bgra8": 4, "rgba8": 4,
                "mono16": 2, "16uc1": 2}
    if enc not in channels:
        raise RecordingError(f"image encoding {msg.encoding!r} is not supported (mono8, mono16, "
                             "bgr8, rgb8, bgra8, rgba8); record rectified mono or colour images")
    rows = data[: h * step].reshape(h, step)
    if channels[enc] == 2:
        big = bool(getattr(msg, "is_bigendian", 0))
        px = rows[:, : 2 * w].copy().view(">u2" if big else "<u2").reshape(h, w)
        return np.asarray((px >> 8).astype(np.uint8))
    px = rows[:, : channels[enc] * w].reshape(h, w, channels[enc]) if channels[enc] > 1 \
        else rows[:, :w]
    if channels[enc] == 1:
        return np.ascontiguousarray(px)
    code = {"bgr8": cv2.COLOR_BGR2GRAY, "8uc3": cv2.COLOR_BGR2GRAY, "rgb8": cv2.COLOR_RGB2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY}[enc]
    return np.asarray(cv2.cvtColor(np.ascontiguousarray(px), code), dtype=np.uint8)


@dataclass
class FrameCounts:
    """The frames an iterator of ``read_camera`` read, used and skipped (damaged), and why the
    first skipped one was."""

    read: int = 0
    used: int = 0
    skipped: int = 0
    first_skip: str = ""


@dataclass(frozen=True)
class Camera:
    """Intrinsics of one camera and the image topic its frames come from."""

    info_topic: str
    image_topic: str
    frame_id: str
    camera_matrix: npt.NDArray[np.float64]
    dist_coeffs: npt.NDArray[np.float64]
    count: int


def read_camera(
    paths: Sequence[Path | str],
    *,
    camera_info_topic: str,
    image_topic: str | None = None,
    time_source: str = "header",
    msg_dirs: Sequence[Path] = (),
    counts: FrameCounts | None = None,
) -> tuple[Camera, Iterator[tuple[int, npt.NDArray[np.uint8]]]]:
    """The camera on ``camera_info_topic`` and a lazy iterator of its frames (``counts``, if
    given, counts them as they are read: read, used, skipped).

    The intrinsics come from the first ``sensor_msgs/CameraInfo`` (``K``/``k``, ``D``/``d``);
    the images from ``image_topic`` (default: the image topic beside the camera info,
    preferring ``rect``, else the only image topic). Frame times are header stamps, or the
    receive time with ``time_source="log"`` or when a stamp is zero.

    Raises:
        TopicError: The camera info or image topic is missing.
    """
    with Source([Path(p) for p in paths], msg_dirs=msg_dirs) as src:
        camera = _describe(src, camera_info_topic, image_topic)
    return camera, _frames(paths, camera, time_source, msg_dirs, counts or FrameCounts())


def _describe(src: Source, camera_info_topic: str, image_topic: str | None) -> Camera:
    topics = {t.name: t for t in src.topics()}
    ci = topics.get(camera_info_topic)
    if ci is None or ci.msgtype != CAMERA_INFO or ci.count == 0:
        have = ", ".join(n for n, t in topics.items() if t.msgtype == CAMERA_INFO) or "none"
        raise TopicError(f"no sensor_msgs/CameraInfo on {camera_info_topic} (camera info "
                         f"topics: {have}); pick one with {param('camera_info_topic')}")
    images = [t for t in topics.values() if t.msgtype in IMAGE_TYPES and t.count]
    if image_topic is not None:
        chosen = [t for t in images if t.name == image_topic]
    else:
        ns = camera_info_topic.rsplit("/", 1)[0]
        near = [t for t in images if t.name.rsplit("/", 1)[0] == ns]
        chosen = sorted(near or images, key=lambda t: ("rect" not in t.name, t.name))[:1]
    if not chosen:
        have = ", ".join(t.name for t in images) or "none"
        raise TopicError(f"no camera image topic {image_topic or ''} (image topics: {have}); "
                         f"pick one with {param('image_topic')}")
    src.require_definition(ci.name, ci.msgtype)
    cb = src.raw(ci.name)
    cam = src.deserialize(cb.data[cb.starts[0] : cb.starts[0] + cb.lengths[0]].tobytes(), ci.msgtype)
    K = np.asarray(getattr(cam, "k", getattr(cam, "K", None)), dtype=np.float64).reshape(3, 3)
    D = np.asarray(getattr(cam, "d", getattr(cam, "D", [])), dtype=np.float64)
    frame_id = str(getattr(getattr(cam, "header", None), "frame_id", "")) or "camera"
    return Camera(info_topic=ci.name, image_topic=chosen[0].name, frame_id=frame_id,
                  camera_matrix=K, dist_coeffs=D, count=chosen[0].count)


def _frames(paths: Sequence[Path | str], camera: Camera, time_source: str,
            msg_dirs: Sequence[Path], counts: FrameCounts
            ) -> Iterator[tuple[int, npt.NDArray[np.uint8]]]:
    from rosbags.highlevel import AnyReader

    with Source([Path(p) for p in paths], msg_dirs=msg_dirs) as src, \
            AnyReader([Path(p) for p in paths]) as reader:
        msgtype = next(t.msgtype for t in src.topics() if t.name == camera.image_topic)
        src.require_definition(camera.image_topic, msgtype)
        conns = [c for c in reader.connections if c.topic == camera.image_topic]
        # one message's bytes at a time: memory stays one frame whatever the length
        for k, (_, log_ns, raw) in enumerate(reader.messages(connections=conns)):
            counts.read += 1
            try:
                msg = src.deserialize(bytes(raw), msgtype)
                image = decode_image(msg, msgtype)
            except Exception as exc:  # a damaged frame: skipped and counted, never passed on
                counts.skipped += 1
                if not counts.first_skip:
                    text = " ".join(str(exc).split()) or type(exc).__name__
                    counts.first_skip = f"image {k} cannot be decoded ({text})"
                continue
            counts.used += 1
            st = msg.header.stamp
            t = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            yield (int(log_ns) if time_source == "log" or t == 0 else t, image)
