"""Sensor streams from decoded BioTac columns, and the tally of what a reading left out.

Counts are judged in their declared types (``BioTacData``'s uint16, ``Biotac``'s int16) before
they become the streams' int16: a count outside the 12-bit range 0..COUNT_MAX is a corrupt
sample of that sensor, left out and counted; so is a BioTacHand slot that names another sensor
in a few messages, and the unplugged pattern in a stream that is otherwise plugged.
"""

from __future__ import annotations

import numpy as np

from biotac_calib.core.errors import RecordingError, param
from biotac_calib.ingest.decode import Columns
from biotac_calib.ingest.recording import FINGERS, ReadStats, SensorStream

UNPLUGGED_PDC = -9784
UNPLUGGED_TAC = 32518
COUNT_MAX = 4095
"""BioTac channels are 12-bit counts: 0..COUNT_MAX; anything else is a corrupt sample."""
MOST_LOST = 0.5
"""A topic whose messages (or a sensor whose samples) are lost beyond this fraction is an error,
not a warning: the recording is not what it claims to be (or its definition is wrong)."""


class Tally:
    """What a reading found besides the data: warnings, counts, the time source per topic."""

    def __init__(self, names: str) -> None:
        self.names = names
        self.warnings: list[str] = []
        self.read = 0
        self.skipped: dict[str, int] = {}
        self.left_out: dict[str, dict[str, int]] = {}
        self.time_sources: dict[str, str] = {}

    def undecodable(self, topic: str, total: int, bad: int, first_error: str) -> None:
        """Count ``bad`` of ``total`` messages of ``topic`` that cannot be deserialized."""
        self.read += total
        if not bad:
            return
        if bad > MOST_LOST * total:
            raise RecordingError(
                f"{self.names}: {topic}: {bad} of {total} messages cannot be deserialized "
                f"(first: {first_error}); the recording is corrupt or the message definition "
                f"wrong (see {param('msg_dirs')})"
            )
        self.skipped["undecodable"] = self.skipped.get("undecodable", 0) + bad
        self.warnings.append(
            f"{self.names}: {topic}: {bad} of {total} messages cannot be deserialized and are "
            f"left out (first: {first_error})"
        )

    def left_out_samples(self, sensor: str, topic: str, total: int, reasons: dict[str, int]) -> None:
        """Count a sensor's samples left out, by reason."""
        reasons = {k: v for k, v in reasons.items() if v}
        if not reasons:
            return
        self.left_out[sensor] = reasons
        for reason, count in sorted(reasons.items()):
            why = (f"counts outside 0..{COUNT_MAX}" if reason == "corrupt"
                   else "the unplugged pattern (pdc -9784, tac 32518)")
            self.warnings.append(
                f"{self.names}: sensor {sensor} ({topic}): {count} of {total} samples have {why} "
                f"({reason}); left out"
            )

    def stats(self) -> ReadStats:
        """The counts so far."""
        return ReadStats(read=self.read, skipped=dict(self.skipped), left_out=dict(self.left_out))


def _int16(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a.astype(np.int16, copy=False))


def _out_of_range(a: np.ndarray) -> np.ndarray:
    """Where counts lie outside 0..COUNT_MAX, judged on the values of their declared type
    (a uint16 40000 is out of range, not the int16 -25536 it would wrap to)."""
    if a.dtype.kind in "iu" and a.dtype.itemsize == 2:
        return a.view(np.uint16) > COUNT_MAX  # a negative int16 is 32768 or more as uint16
    return (a < 0) | (a > COUNT_MAX)


def _any_out_of_range(a: np.ndarray) -> bool:
    """Whether any count of ``a`` lies outside 0..COUNT_MAX (one reduction, no mask)."""
    if a.size == 0:
        return False
    if a.dtype.kind in "iu" and a.dtype.itemsize == 2:
        return int(a.view(np.uint16).max()) > COUNT_MAX
    return bool(a.min() < 0 or a.max() > COUNT_MAX)


def _electrodes(cols: Columns, path: str, sensor: str, topic: str) -> np.ndarray:
    if path in cols.ragged:
        _, counts = cols.ragged[path]
        found = sorted({int(c) for c in np.unique(counts)})
        raise RecordingError(
            f"{topic}: sensor {sensor} has mixed electrode counts ({', '.join(map(str, found))}) "
            "between messages; a BioTac and a BioTac SP cannot share one stream - split the "
            "recording in time"
        )
    e = cols.get(path)
    if e.shape[1] not in (19, 24):
        raise RecordingError(
            f"{topic}: sensor {sensor} has {e.shape[1]} electrodes per sample; expected 19 "
            "(BioTac) or 24 (BioTac SP)"
        )
    return e


def _pac(cols: Columns, path: str | None, fallback: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """A sensor's pac samples (declared type) and per-row counts."""
    if path is not None and cols.has(path):
        values, counts = cols.values_and_counts(path)
    else:
        values = np.stack(fallback, axis=1).reshape(-1)
        counts = np.full(cols.n, len(fallback), np.int64)
    return values, counts.astype(np.int64)


def _sensor_stream(tally: Tally, sid: str, topic: str, msgtype: str, t_ns: np.ndarray, *,
                   electrodes: np.ndarray, pdc: np.ndarray, tdc: np.ndarray, tac: np.ndarray,
                   pac0: np.ndarray, pac1: np.ndarray, pac: tuple[np.ndarray, np.ndarray],
                   other_sensor: np.ndarray | None = None,
                   serial: str | None = None) -> SensorStream | None:
    """One sensor's stream from its columns (declared types), or None when it reads as unplugged.

    Samples with a count outside 0..COUNT_MAX (or, in a BioTacHand, a slot that names another
    sensor: ``other_sensor``) are corrupt and left out, and so are samples with the unplugged
    pattern in a stream that is otherwise plugged; each is counted in the tally.
    """
    n = t_ns.shape[0]
    pac_values, pac_counts = pac
    dead = (_int16(pdc) == UNPLUGGED_PDC) & (_int16(tac) == UNPLUGGED_TAC)
    if dead.any():
        dead &= ~electrodes.any(axis=1)
        if n and dead.mean() > 0.5:
            return None
    bad = np.zeros(n, bool) if other_sensor is None else other_sensor.copy()
    # one reduction per channel first: a clean stream (the usual case) builds no masks
    if _any_out_of_range(electrodes):
        bad |= _out_of_range(electrodes).any(axis=1)
    for channel in (pdc, tdc, tac, pac0, pac1):
        if _any_out_of_range(channel):
            bad |= _out_of_range(channel)
    if _any_out_of_range(pac_values):
        bad[np.repeat(np.arange(n), pac_counts)[_out_of_range(pac_values)]] = True
    bad &= ~dead
    if int(bad.sum()) > MOST_LOST * n:
        raise RecordingError(
            f"{tally.names}: sensor {sid} ({topic}): {int(bad.sum())} of {n} samples have counts "
            f"outside 0..{COUNT_MAX}: these are not raw BioTac counts, or the recording is corrupt"
        )
    tally.left_out_samples(sid, topic, n, {"corrupt": int(bad.sum()), "unplugged": int(dead.sum())})
    lost = bad | dead
    if lost.any():
        keep = ~lost
        t_ns, electrodes, pdc, tdc, tac, pac0, pac1 = (
            a[keep] for a in (t_ns, electrodes, pdc, tdc, tac, pac0, pac1))
        pac_values = pac_values[np.repeat(keep, pac_counts)]
        pac_counts = pac_counts[keep]
    return SensorStream(
        id=sid, topic=topic, msgtype=msgtype, t_ns=t_ns.copy(), electrodes=_int16(electrodes),
        pdc=_int16(pdc), tdc=_int16(tdc), tac=_int16(tac), pac0=_int16(pac0), pac1=_int16(pac1),
        pac_values=_int16(pac_values),
        pac_offsets=np.concatenate([[0], np.cumsum(pac_counts)]).astype(np.int64),
        serial=serial,
    )


def biotac_all_streams(cols: Columns, t_ns: np.ndarray, topic: str, msgtype: str,
                       prefix: str, tally: Tally) -> tuple[list[SensorStream], list[str]]:
    """The streams of a BiotacAll topic (finger ids, ``prefix`` for a left hand) and the ids
    that read as unplugged."""
    streams, unplugged = [], []
    for i, finger in enumerate(FINGERS):
        base = f"tactiles.{i}."
        if not cols.has(base + "pdc"):
            continue
        sid = f"{prefix}{finger}"
        pac0, pac1 = cols.get(base + "pac0"), cols.get(base + "pac1")
        stream = _sensor_stream(
            tally, sid, topic, msgtype, t_ns, electrodes=_electrodes(cols, base + "electrodes", sid, topic),
            pdc=cols.get(base + "pdc"), tdc=cols.get(base + "tdc"), tac=cols.get(base + "tac"),
            pac0=pac0, pac1=pac1, pac=_pac(cols, base + "pac", [pac0, pac1]))
        if stream is None:
            unplugged.append(sid)
        else:
            streams.append(stream)
    return streams, unplugged


def _slot_position(positions: np.ndarray, topic: str, j: int) -> tuple[int, np.ndarray]:
    """The sensor position of BioTacHand slot ``j`` and the rows that name another one.

    A few such rows (at most 1 %, or one) are damaged bytes: corrupt samples. More are sensors
    that really change places, which cannot be told apart: an error.
    """
    values, counts = np.unique(positions, return_counts=True)
    position = int(values[np.argmax(counts)])
    other = positions != position
    if int(other.sum()) > max(1, positions.size // 100):
        raise RecordingError(
            f"{topic}: bt_data[{j}] changes bt_position between messages "
            f"({', '.join(map(str, values[:4]))}); cannot tell the sensors apart"
        )
    return position, other


def biotac_hand_streams(cols: Columns, t_ns: np.ndarray, topic: str, msgtype: str,
                        serials: list[str], tally: Tally) -> tuple[list[SensorStream], list[str]]:
    """The streams of a BioTacHand topic (ids ``bt<position>``) and the ids that read as
    unplugged."""
    streams, unplugged = [], []
    j = 0
    while cols.has(f"bt_data.{j}.pdc_data"):
        base = f"bt_data.{j}."
        position, other = _slot_position(cols.get(base + "bt_position"), topic, j)
        sid = f"bt{position}"
        pac_all = cols.get(base + "pac_data")
        stream = _sensor_stream(
            tally, sid, topic, msgtype, t_ns,
            electrodes=_electrodes(cols, base + "electrode_data", sid, topic),
            pdc=cols.get(base + "pdc_data"), tdc=cols.get(base + "tdc_data"),
            tac=cols.get(base + "tac_data"), pac0=pac_all[:, 0], pac1=pac_all[:, 1],
            pac=_pac(cols, base + "pac_data", []), other_sensor=other,
            serial=serials[j] if j < len(serials) else None)
        if stream is None:
            unplugged.append(sid)
        else:
            streams.append(stream)
        j += 1
    return streams, unplugged
