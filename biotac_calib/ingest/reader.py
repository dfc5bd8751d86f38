"""``read_recording``: recording file(s) in, a typed columnar ``Recording`` out."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.core.errors import BiotacCalibError, OptionError, RecordingError, TopicError, param
from biotac_calib.ingest import message_types as T  # noqa: N812
from biotac_calib.ingest.batch import RawBatch
from biotac_calib.ingest.decode import Columns, decode_batch
from biotac_calib.ingest.decoded_streams import (
    COUNT_MAX,
    MOST_LOST,
    UNPLUGGED_PDC,
    UNPLUGGED_TAC,
    Tally,
    biotac_all_streams,
    biotac_hand_streams,
)
from biotac_calib.ingest.recording import (
    Recording,
    SensorStream,
    TagPoses,
    TopicInfo,
    Wrench,
)
from biotac_calib.ingest.storage.containers import Source

__all__ = ["COUNT_MAX", "MOST_LOST", "UNPLUGGED_PDC", "UNPLUGGED_TAC", "read_recording",
           "tag_id_of_frame"]

TACTILE_TYPES = (T.BIOTAC_ALL, T.BIOTAC_HAND)
TAG_TYPES = (T.APRILTAGS_ARRAY, T.APRILTAG_ARRAY)
DEFAULT_TACTILE_TOPICS = ("/rh/tactile", "/lh/tactile", "/biotac_pub")
DEFAULT_WRENCH_TOPIC = "/wireless_ft/wrench_3"
DEFAULT_TAG_TOPIC = "/tag_detections"
TIME_SOURCES = ("header", "log")

_MAX_ERROR = 400
"""Characters of an error message at most (a damaged definition quoted whole is kilobytes)."""

_TAG_FRAME = re.compile(r"(?:^|[_:/.\-])(?:tag)?(\d+)$", re.IGNORECASE)


def tag_id_of_frame(frame: str) -> int | None:
    """Tag id in a tf child frame name, else None.

    A tag frame has ``tag`` in its name and ends in the id, alone or after a separator
    (``_ : / . -``): ``tag_1``, ``tag36h11:9``, ``/tag16h5_12``, ``Tag_3``, ``tag_marker_5``,
    ``tag7``. ``base_link``, ``camera_2`` and a bare family (``tag36h11``) are not tags.
    """
    m = _TAG_FRAME.search(frame.strip("/")) if "tag" in frame.lower() else None
    return int(m.group(1)) if m else None


def _topic_list(topics: Sequence[TopicInfo]) -> str:
    return ", ".join(f"{t.name} [{t.msgtype}]" for t in topics) or "none"


def _pick_topics(
    topics: Sequence[TopicInfo], requested: Sequence[str] | None, types: Sequence[str] | None,
    what: str, parameter: str,
) -> list[TopicInfo]:
    by_name = {t.name: t for t in topics}
    if requested:
        picked = []
        for name in requested:
            if name not in by_name:
                raise TopicError(
                    f"no topic {name} in the recording (topics: {_topic_list(topics)}); "
                    f"pick one with {param(parameter)}"
                )
            info = by_name[name]
            if types is not None and info.msgtype not in types:
                raise TopicError(
                    f"topic {name} has type {info.msgtype}, not a {what} type ({', '.join(types)})"
                )
            picked.append(info)
        return picked
    return [t for t in topics if types is None or t.msgtype in types]


def _tactile_kind(src: Source, info: TopicInfo) -> str:
    """``all`` (BiotacAll layout), ``hand`` (BioTacHand layout) for a tactile topic.

    Forks of the Shadow and Penn messages live in other packages; a type counts by its
    fields (``tactiles`` or ``bt_data``), so ``tactile_topics`` plus ``msg_dirs`` reads them.
    """
    if info.msgtype == T.BIOTAC_ALL:
        return "all"
    if info.msgtype == T.BIOTAC_HAND:
        return "hand"
    src.require_definition(info.name, info.msgtype)
    names = {name for name, _ in src.fielddefs[info.msgtype][1]}
    if "tactiles" in names:
        return "all"
    if "bt_data" in names:
        return "hand"
    raise TopicError(
        f"topic {info.name} has type {info.msgtype}, not a BioTac type ({', '.join(TACTILE_TYPES)} "
        "or a type with their fields)"
    )


def _stamps(cols: Columns, log_ns: np.ndarray, *, time_source: str, topic: str,
            tally: Tally) -> np.ndarray:
    """Header stamps (or log times) as int64 ns; zero stamps fall back to log time.

    ``log_ns`` holds the decoded rows' receive times. Messages that share a stamp with the one
    before are kept in recording order and counted in a warning.
    """
    used = "log"
    if time_source == "log" or not cols.has("header.stamp.sec"):
        t = log_ns.astype(np.int64)
    else:
        sec = cols.get("header.stamp.sec").astype(np.int64)
        nsec = cols.get("header.stamp.nanosec").astype(np.int64)
        t = sec * 1_000_000_000 + nsec
        zero = t == 0
        used = "header"
        # A recorder that never filled the header leaves every stamp zero; a stray zero
        # stamp among real ones is data, and shows up below as time going backwards.
        if zero.mean() > 0.5:
            tally.warnings.append(
                f"{topic}: {int(zero.sum())} of {t.size} header stamps are zero; "
                "using the bag receive time for this topic"
            )
            t = log_ns.astype(np.int64)
            used = "log"
    tally.time_sources[topic] = used
    _check_monotonic(t, topic, used, cols.index, tally.names)
    same = int(np.count_nonzero(t[1:] == t[:-1]))
    if same:
        what = "header stamp" if used == "header" else "receive time"
        tally.warnings.append(
            f"{topic}: {same} of {t.size} messages have the same {what} as the message before "
            "(duplicate stamps); kept in recording order"
        )
    return t


def _check_monotonic(t: np.ndarray, topic: str, time_source: str, index: np.ndarray,
                     names: str) -> None:
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        other = "log" if time_source == "header" else "header"
        raise RecordingError(
            f"{names}: {topic}: {time_source} timestamps go backwards at message {int(index[i])} "
            f"({t[i - 1] / 1e9:.6f} s -> {t[i] / 1e9:.6f} s, {back.size} times); "
            f"try {param('time_source')} {other}"
        )


def _decode(src: Source, topic: str, msgtype: str, batch: RawBatch) -> Columns:
    src.require_definition(topic, msgtype)
    return decode_batch(
        batch.data, batch.starts, batch.lengths, msgtype=msgtype, fielddefs=src.fielddefs,
        cdr=src.is2, deserialize=lambda raw: src.deserialize(raw, msgtype),
    )


def _first_message(src: Source, msgtype: str, batch: RawBatch, cols: Columns) -> Any:
    """The first message that deserializes (its strings: serials, frame ids)."""
    k = int(cols.index[0])
    raw = batch.data[batch.starts[k] : batch.starts[k] + batch.lengths[k]].tobytes()
    return src.deserialize(raw, msgtype)


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _read_tags(src: Source, info: TopicInfo, time_source: str, tally: Tally, *,
               required: bool = False) -> dict[int, TagPoses]:
    """Tag poses from an AprilTag detection array topic or /tf (low rate: generic decoding).

    On /tf only transforms to tag frames (``tag_id_of_frame``) count, and only those under the
    camera: the most frequent parent of tag frames (AprilTag nodes publish the tag frames
    straight under the camera's optical frame, so no chaining is needed). With ``required``
    (the topic was asked for), /tf without tag frames is a TopicError.
    """
    batch = src.raw(info.name)
    src.require_definition(info.name, info.msgtype)
    rows: dict[int, list[tuple[int, str, tuple[float, ...]]]] = {}
    tf = info.msgtype == T.TF_MESSAGE
    zero_stamps = detections = 0
    undecodable: list[int] = []
    first_error = ""
    for k in range(len(batch)):
        raw = batch.data[batch.starts[k] : batch.starts[k] + batch.lengths[k]].tobytes()
        try:
            msg = src.deserialize(raw, info.msgtype)
        except Exception as exc:  # damaged: left out and counted, as the bulk path does
            first_error = first_error or f"message {k} of type {info.msgtype}: {exc}"
            undecodable.append(k)
            continue
        log_t = int(batch.log_ns[k])
        found: list[tuple[int, Any, Any]] = []  # tag id, header, pose
        if tf:
            for transform in msg.transforms:
                tag_id = tag_id_of_frame(transform.child_frame_id)
                if tag_id is not None:
                    tr = transform.transform
                    found.append((tag_id, transform.header, (tr.translation, tr.rotation)))
        else:
            for det in msg.detections:
                ids = det.id if info.msgtype == T.APRILTAG_ARRAY else [det.id]
                if len(ids) != 1:
                    continue  # tag bundles carry no single id
                if info.msgtype == T.APRILTAG_ARRAY:
                    header, pose = det.pose.header, det.pose.pose.pose
                else:
                    header, pose = det.pose.header, det.pose.pose
                found.append((int(ids[0]), header, (pose.position, pose.orientation)))
        for tag_id, header, (p, q) in found:
            t = _stamp_ns(header.stamp)
            detections += 1
            if time_source == "log" or t == 0:
                zero_stamps += time_source != "log"
                t = log_t
            frame = header.frame_id.strip("/") if tf else header.frame_id
            rows.setdefault(tag_id, []).append(
                (t, frame, (p.x, p.y, p.z, q.x, q.y, q.z, q.w))
            )
    tally.undecodable(info.name, len(batch), len(undecodable), first_error)
    if zero_stamps:
        tally.warnings.append(f"{info.name}: {zero_stamps} tag stamps are zero; used the receive time")
    tally.time_sources[info.name] = (
        "log" if time_source == "log" or (detections and zero_stamps == detections)
        else "mixed" if zero_stamps else "header")
    if tf:
        rows = _under_camera(rows, info.name, tally.warnings, required=required)
    tags: dict[int, TagPoses] = {}
    for tag_id in sorted(rows):
        entries = sorted(rows[tag_id], key=lambda r: r[0])
        values = np.array([e[2] for e in entries], np.float64)
        tags[tag_id] = TagPoses(
            tag_id=tag_id, frame_id=entries[0][1],
            t_ns=np.array([e[0] for e in entries], np.int64),
            translation_m=values[:, :3].copy(), quaternion_xyzw=values[:, 3:].copy(),
        )
    return tags


def _under_camera(rows: dict[int, list[tuple[int, str, tuple[float, ...]]]], topic: str,
                  warnings: list[str], *, required: bool
                  ) -> dict[int, list[tuple[int, str, tuple[float, ...]]]]:
    """The /tf tag rows whose parent is the camera (the most frequent parent of tag frames)."""
    parents: dict[str, int] = {}
    for entries in rows.values():
        for _, frame, _ in entries:
            parents[frame] = parents.get(frame, 0) + 1
    if not parents:
        if required:
            raise TopicError(f"no AprilTag frames (tag_<id>, tag36h11:<id>) in {topic}; "
                             f"pick the detections topic with {param('tag_topic')}")
        return rows
    camera = max(sorted(parents), key=lambda f: parents[f])
    if len(parents) > 1:
        others = sum(n for f, n in parents.items() if f != camera)
        warnings.append(f"{topic}: {others} tag transforms not under the camera frame "
                        f"{camera!r} left out (parents: {', '.join(sorted(parents))})")
    kept = {tag_id: [e for e in entries if e[1] == camera] for tag_id, entries in rows.items()}
    return {tag_id: entries for tag_id, entries in kept.items() if entries}


def read_recording(
    paths: Sequence[Path | str],
    *,
    tactile_topics: Sequence[str] | None = None,
    wrench_topic: str | None = None,
    tag_topic: str | None = None,
    time_source: str = "header",
    msg_dirs: Sequence[Path] = (),
    require_tactile: bool = True,
    strict: bool = False,
) -> Recording:
    """Read BioTac, wrench and AprilTag data from one recording (or split ROS1 bags).

    Damaged messages are left out and counted (``Recording.counts``, with a warning naming
    the file): messages rosbags cannot deserialize, and samples of a sensor with a count
    outside its 12-bit range 0..4095. More than half of a topic's messages (or a sensor's
    samples) lost is an error.

    Args:
        paths: ``.bag`` file(s), a ROS2 bag folder, or a ``.mcap`` / ``.db3`` file.
        tactile_topics: BioTac topics to read (default: every topic of a BioTac type).
        wrench_topic: ``geometry_msgs/WrenchStamped`` topic (default: /wireless_ft/wrench_3,
            else the only wrench topic).
        tag_topic: AprilTag detection array or ``/tf`` topic (default: /tag_detections, else
            the only detection topic, else /tf if it carries tag frames). From /tf come the
            transforms to tag frames (``tag_id_of_frame``) under the camera frame.
        time_source: ``header`` (message stamps; zero stamps fall back to log time with a
            warning) or ``log`` (bag receive time).
        msg_dirs: Folders of extra ``.msg`` definitions.
        require_tactile: Raise when there is no BioTac topic.
        strict: Raise instead of leaving out any message or sample.

    Returns:
        The recording; unplugged sensors are listed in ``unplugged``, not in ``sensors``.

    Raises:
        RecordingError: Unreadable, empty, corrupt or inconsistent input (the message names
            the file); with ``strict``, any message or sample left out.
        TopicError: A requested topic is missing or of the wrong type, or a requested /tf
            topic has no tag frames.
        MessageDefinitionError: A needed message type has no definition.
    """
    if time_source not in TIME_SOURCES:
        raise OptionError("time_source", f"must be header or log, not {time_source!r}")
    names = ", ".join(str(p) for p in paths)
    try:
        rec = _read(paths, names, tactile_topics=tactile_topics, wrench_topic=wrench_topic,
                    tag_topic=tag_topic, time_source=time_source, msg_dirs=msg_dirs,
                    require_tactile=require_tactile)
    except RecordingError as exc:
        # Every data error is one line and names the file it comes from, whichever layer (or
        # library quoting a damaged definition) raised it.
        text = " ".join(str(exc).split())
        if len(text) > _MAX_ERROR:
            text = text[: _MAX_ERROR - 3] + "..."
        if not any(str(p) in text for p in paths):
            text = f"{names}: {text}"
        if text == str(exc):
            raise
        raise type(exc)(text) from None
    except (BiotacCalibError, MemoryError):
        raise
    except Exception as exc:
        # Damage no check above foresaw must still be one line naming the file; the cause
        # stays chained for a traceback on request.
        text = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise RecordingError(
            f"{names}: the recording cannot be read ({type(exc).__name__}: {text}); it may be "
            "truncated or corrupt"
        ) from exc
    if strict and rec.counts.lost:
        raise RecordingError(
            f"{names}: {rec.counts.line()}; {param('strict')} refuses a recording that loses "
            "messages or samples"
        )
    return rec


def _read(
    paths: Sequence[Path | str],
    names: str,
    *,
    tactile_topics: Sequence[str] | None,
    wrench_topic: str | None,
    tag_topic: str | None,
    time_source: str,
    msg_dirs: Sequence[Path],
    require_tactile: bool,
) -> Recording:
    tally = Tally(names)
    with Source([Path(p) for p in paths], msg_dirs=msg_dirs) as src:
        topics = src.topics()
        if sum(t.count for t in topics) == 0:
            raise RecordingError(f"{names} holds no messages (empty recording)")
        tactile = _pick_topics(topics, tactile_topics, None, "BioTac", "tactile_topics") \
            if tactile_topics else [t for t in topics if t.msgtype in TACTILE_TYPES]
        if not tactile and require_tactile:
            raise TopicError(
                f"no BioTac topic in {names} (topics: {_topic_list(topics)}); BioTac data is "
                f"{' or '.join(TACTILE_TYPES)}: pick a topic with {param('tactile_topics')} (and "
                f"give its definition with {param('msg_dirs')})"
            )
        sensors: dict[str, SensorStream] = {}
        unplugged: list[str] = []
        fast = generic = 0
        for info in tactile:
            if info.count == 0:
                raise RecordingError(f"{info.name} holds no messages")
            kind = _tactile_kind(src, info)
            batch = src.raw(info.name)
            cols = _decode(src, info.name, info.msgtype, batch)
            tally.undecodable(info.name, len(batch), int(cols.undecodable.size), cols.first_error)
            fast += len(batch) - cols.generic_rows
            generic += cols.generic_rows - int(cols.undecodable.size)
            t_ns = _stamps(cols, batch.log_ns[cols.index], time_source=time_source,
                           topic=info.name, tally=tally)
            if kind == "all":
                prefix = "lh_" if info.name.startswith("/lh") else ""
                found, dead = biotac_all_streams(cols, t_ns, info.name, info.msgtype, prefix, tally)
            else:
                first = _first_message(src, info.msgtype, batch, cols)
                serials = [d.bt_serial for d in first.bt_data]
                found, dead = biotac_hand_streams(cols, t_ns, info.name, info.msgtype, serials,
                                                   tally)
            for stream in found:
                if stream.id in sensors:
                    raise RecordingError(
                        f"sensor {stream.id} appears on {sensors[stream.id].topic} and "
                        f"{stream.topic}; read one of them with {param('tactile_topics')}"
                    )
                sensors[stream.id] = stream
            unplugged += dead
            if dead:
                tally.warnings.append(f"unplugged sensor(s) left out: {', '.join(dead)}")

        wrench = _read_wrench(src, topics, wrench_topic, time_source, tally)
        tags: dict[int, TagPoses] = {}
        tag_info = _pick_tag_topic(topics, tag_topic)
        if tag_info is not None:
            tags = _read_tags(src, tag_info, time_source, tally, required=bool(tag_topic))
        return Recording(
            sources=src.sources(), topics=topics, sensors=sensors, unplugged=tuple(unplugged),
            wrench=wrench, tags=tags, time_source=time_source, warnings=tuple(tally.warnings),
            decoded_fast=fast, decoded_generic=generic, time_sources=dict(tally.time_sources),
            counts=tally.stats(),
        )


def _read_wrench(src: Source, topics: Sequence[TopicInfo], wrench_topic: str | None,
                 time_source: str, tally: Tally) -> Wrench | None:
    candidates = _pick_topics(topics, [wrench_topic] if wrench_topic else None,
                              (T.WRENCH_STAMPED,), "wrench", "wrench_topic")
    if not candidates:
        return None
    if len(candidates) > 1:
        preferred = [c for c in candidates if c.name == DEFAULT_WRENCH_TOPIC]
        if not preferred:
            tally.warnings.append(
                f"several wrench topics ({', '.join(c.name for c in candidates)}); using "
                f"{candidates[0].name}, pick another with {param('wrench_topic')}"
            )
        candidates = preferred or candidates[:1]
    info = candidates[0]
    if info.count == 0:
        return None
    batch = src.raw(info.name)
    cols = _decode(src, info.name, info.msgtype, batch)
    tally.undecodable(info.name, len(batch), int(cols.undecodable.size), cols.first_error)
    t_ns = _stamps(cols, batch.log_ns[cols.index], time_source=time_source, topic=info.name,
                   tally=tally)
    force = np.stack([cols.get(f"wrench.force.{a}") for a in "xyz"], axis=1).astype(np.float64)
    torque = np.stack([cols.get(f"wrench.torque.{a}") for a in "xyz"], axis=1).astype(np.float64)
    frame = _first_message(src, info.msgtype, batch, cols).header.frame_id
    return Wrench(topic=info.name, frame_id=frame, t_ns=t_ns, force_n=force, torque_nm=torque)


def _pick_tag_topic(topics: Sequence[TopicInfo], tag_topic: str | None) -> TopicInfo | None:
    if tag_topic:
        return _pick_topics(topics, [tag_topic], (*TAG_TYPES, T.TF_MESSAGE), "tag", "tag_topic")[0]
    detections = [t for t in topics if t.msgtype in TAG_TYPES and t.count]
    if detections:
        preferred = [t for t in detections if t.name == DEFAULT_TAG_TOPIC]
        return (preferred or detections)[0]
    tf = [t for t in topics if t.msgtype == T.TF_MESSAGE and t.name == "/tf" and t.count]
    return tf[0] if tf else None
