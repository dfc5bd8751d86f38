"""``replay -o OUT.mcap``: the processed signals as ROS 2 messages, viewable in Foxglove.

One topic per sensor, ``/biotac_calib/<id>/processed``, of ``biotac_calib_msgs/msg/
BiotacProcessed`` (``MSG_DEF``): the tared electrodes and pdc (float32), contact() and the
normalization state, the offset resets, and where the calibration has a force estimator the
estimated contact point (m, BioTac frame) and normal force (N); NaN where there is none. The
schema is embedded (``ros2msg``, with its dependencies), the messages are CDR and the chunks
zstd-compressed, so Foxglove, the ``mcap`` reader and rosbags open the file as it is.

The messages are serialized in bulk (``sim.serialize.Layout``: one structured array per
sensor, its first row checked against rosbags) and written in time order across sensors.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.jobs.replay_job import ReplayRun
    from biotac_calib.pipeline.replay import ReplayResult

MSG_TYPE = "biotac_calib_msgs/msg/BiotacProcessed"
MSG_DEF = """\
# One BioTac sample after biotac-calib's preprocessing (thesis fig. 3.6).
std_msgs/Header header
string sensor_id
float32[] electrodes
float32 pdc
bool contact
bool state_contact
bool offset_reset
geometry_msgs/Point contact_point
float32 normal_force
"""
"""electrodes, pdc: tared (normalized) counts; contact: contact() of the tared pdc;
state_contact: the normalization state machine is not idle; offset_reset: the offset was
re-taken at this sample; contact_point (m) and normal_force (N): the calibration's estimate
(NaN: no force calibration, or no contact)."""
TOPIC = "/biotac_calib/{sensor}/processed"


def replay_typestore() -> Any:
    """The ROS 2 typestore with ``MSG_TYPE`` registered."""
    from rosbags.typesys import get_types_from_msg

    from biotac_calib.ingest.message_types import make_typestore

    store = make_typestore(ros2=True)
    store.register(get_types_from_msg(MSG_DEF, MSG_TYPE))
    return store


def _layout(k: int, sensor: str) -> Any:
    from biotac_calib.sim.serialize import Layout

    lay = Layout(cdr=True)
    lay.ros2_header("header", f"biotac_{sensor}")
    lay.string("sensor_id", sensor)
    lay.sequence("electrodes", "<f4", k)
    lay.field("pdc", "<f4")
    lay.field("contact", "u1")
    lay.field("state_contact", "u1")
    lay.field("offset_reset", "u1")
    lay.field("contact_point", "<f8", 3)
    lay.field("normal_force", "<f4")
    return lay


def _estimates(r: ReplayResult, sections: dict[str, Any] | None, on: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and contact point (m) per sample; NaN without a force calibration and out of
    contact() (``on``)."""
    n = len(r)
    force, point = np.full(n, np.nan), np.full((n, 3), np.nan)
    if not sections:
        return force, point
    from biotac_calib.core.errors import CalibrationFileError
    from biotac_calib.estimators import ForceEstimator

    try:
        est = ForceEstimator.from_calibration(sections, kind="idw")
    except CalibrationFileError:
        return force, point
    if on.any():
        f, c = est.estimate_many(np.asarray(r.normalized_electrodes)[on],
                                 np.asarray(r.normalized_pdc)[on])
        force[on], point[on] = f, np.asarray(c) / 1000.0
    return force, point


def _messages(sid: str, r: ReplayResult, sections: dict[str, Any] | None) -> np.ndarray:
    from biotac_calib.pipeline.contact_detector import contact_states
    from biotac_calib.sim.serialize import fill_stamp

    k = r.normalized_electrodes.shape[1]
    arr = _layout(k, sid).new(len(r))
    fill_stamp(arr, "header", r.t_ns)
    if k:
        arr["electrodes"] = np.asarray(r.normalized_electrodes, np.float32)
    arr["pdc"] = np.asarray(r.normalized_pdc, np.float32)
    on = contact_states(r.normalized_pdc)
    arr["contact"] = on
    arr["state_contact"] = np.asarray(r.contact, bool)
    arr["offset_reset"] = np.isin(np.arange(len(r)), r.offset_reset_indices)
    force, point = _estimates(r, sections, on)
    arr["contact_point"] = point
    arr["normal_force"] = force.astype(np.float32)
    return arr


def _check_first(arr: np.ndarray, store: Any) -> None:
    """The first message, serialized by rosbags, must be the bulk bytes (a layout mistake
    cannot go unnoticed)."""
    from biotac_calib.sim.serialize import check_against_rosbags, rows

    t = store.types
    m = arr[0]
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=int(m["header.sec"]),
                                               nanosec=int(m["header.nsec"])),
        frame_id=bytes(m["header.frame_id"]).rstrip(b"\0").decode())
    names = arr.dtype.names or ()
    msg = t[MSG_TYPE](
        header=header, sensor_id=bytes(m["sensor_id"]).rstrip(b"\0").decode(),
        electrodes=np.asarray(m["electrodes"] if "electrodes" in names else [], np.float32),
        pdc=float(m["pdc"]), contact=bool(m["contact"]), state_contact=bool(m["state_contact"]),
        offset_reset=bool(m["offset_reset"]),
        contact_point=t["geometry_msgs/msg/Point"](*[float(v) for v in m["contact_point"]]),
        normal_force=float(m["normal_force"]))
    check_against_rosbags(rows(arr[:1])[0], msg, MSG_TYPE, store, cdr=True)


def write_replay_mcap(run: ReplayRun, path: Path, calibration: Calibration | None = None
                      ) -> Path:
    """The processed signals of ``run`` as a ROS 2 mcap at ``path`` (atomically)."""
    from mcap.writer import CompressionType, Writer

    from biotac_calib.core.files import atomic_path
    from biotac_calib.sim.serialize import rows

    store = replay_typestore()
    schema_text, _ = store.generate_msgdef(MSG_TYPE, ros_version=2)
    per_sensor = []
    for sid, r in sorted(run.results.items()):
        sections = None if calibration is None else calibration.sensors.get(sid)
        arr = _messages(sid, r, sections)
        if len(arr):
            _check_first(arr, store)
        per_sensor.append((sid, np.asarray(r.t_ns, np.int64), rows(arr)))
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="biotac-calib")
        schema = w.register_schema(MSG_TYPE, "ros2msg", schema_text.encode())
        channels = [w.register_channel(TOPIC.format(sensor=sid), "cdr", schema)
                    for sid, _, _ in per_sensor]
        t_all = np.concatenate([t for _, t, _ in per_sensor]) if per_sensor else np.zeros(0)
        which = np.concatenate([np.full(t.size, i) for i, (_, t, _) in enumerate(per_sensor)]
                               ) if per_sensor else np.zeros(0, int)
        index = np.concatenate([np.arange(t.size) for _, t, _ in per_sensor]
                               ) if per_sensor else np.zeros(0, int)
        # time order across the sensors; a sensor's own order is kept on ties
        order = np.lexsort((index, which, t_all))
        for j in order.tolist():
            i, row = int(which[j]), int(index[j])
            t = int(t_all[j])
            w.add_message(channels[i], log_time=t, data=per_sensor[i][2][row].tobytes(),
                          publish_time=t, sequence=row)
        w.finish()
    return path
