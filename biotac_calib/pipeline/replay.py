"""Offline replay of the preprocessing pipeline (thesis fig. 3.6) as the runtime runs it.

Stages in order: temperature subtraction (eq. 3.6) -> EMA filter (eq. 3.7, electrodes, pdc
and tdc; pac and tac are not filtered) -> normalization (3.2.3) -> calibration stage.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from biotac_calib.ingest.recording import SensorStream
from biotac_calib.options.pipeline_config import DEFAULT_CONFIG, PipelineConfig
from biotac_calib.pipeline.calibration_stage import CalibrationStep, calibrate
from biotac_calib.pipeline.ema_filter import ema
from biotac_calib.pipeline.normalization import normalize
from biotac_calib.pipeline.temperature_stage import check_alpha, subtract_temperature_t

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class ReplayResult:
    """Every stage's output for one sensor. Arrays are read-only; float64 unless said.

    Attributes:
        sensor_id: The stream's sensor id.
        t_ns: Sample times, int64.
        raw_electrodes: Input electrodes, n x k (the stream's int16 counts, not copied).
        raw_pdc: Input pdc (the stream's int16 counts).
        raw_tdc: Input tdc (the stream's int16 counts).
        temp_electrodes: After temperature subtraction (eq. 3.6), n x k; equal to the raw
            electrodes when ``temperature_compensated`` is False.
        filtered_electrodes: After the EMA (eq. 3.7), n x k.
        filtered_pdc: EMA of pdc, n.
        filtered_tdc: EMA of tdc, n.
        normalized_electrodes: Tared electrodes (3.2.3), n x k.
        normalized_pdc: Tared pdc, n.
        contact: Normalization state per sample, True = contact / not idle.
        offset_reset_indices: Samples where the offset was re-taken (after the initial one),
            int64.
        manual_reset_indices: Those of them caused by a manual reset, int64.
        auto_reset_indices: Those of them caused by the automatic reset of a stuck offset
            (``PipelineConfig.auto_reset_pushes``), int64.
        offset_index: Per sample, the sample whose values are the offset in force, int64.
        calibrated_electrodes: After the calibration stage (identity for now), n x k.
        calibrated_pdc: After the calibration stage, n.
        normalized_pac0, normalized_pac1: The buffered pac samples tared like the electrodes
            (3.2.3 shifts every value but tdc and tac to 0), n.
        normalized_pac_values: Every pac sample minus the mean pac of its offset sample's
            message, in the stream's ``pac_values`` layout (rows by ``pac_offsets``).
        temperature_compensated: Whether stage 1 ran (an alpha was given).
        config: The settings used.
    """

    sensor_id: str
    t_ns: IntArray
    raw_electrodes: npt.NDArray[np.int16]
    raw_pdc: npt.NDArray[np.int16]
    raw_tdc: npt.NDArray[np.int16]
    temp_electrodes: FloatArray
    filtered_electrodes: FloatArray
    filtered_pdc: FloatArray
    filtered_tdc: FloatArray
    normalized_electrodes: FloatArray
    normalized_pdc: FloatArray
    contact: BoolArray
    offset_reset_indices: IntArray
    manual_reset_indices: IntArray
    auto_reset_indices: IntArray
    offset_index: IntArray
    calibrated_electrodes: FloatArray
    calibrated_pdc: FloatArray
    normalized_pac0: FloatArray
    normalized_pac1: FloatArray
    normalized_pac_values: FloatArray
    temperature_compensated: bool
    config: PipelineConfig

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def tare_pac(stream: SensorStream, offset_index: IntArray
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """pac0, pac1 and every pac sample tared with the offset sample in force (3.2.3).

    A message's pac samples are shifted by the mean pac of the offset sample's message (a
    message carries one burst of the AC pressure, so its mean is its rest level).
    """
    idx = np.asarray(offset_index, dtype=np.int64)
    pac0 = stream.pac0.astype(np.float64)
    pac1 = stream.pac1.astype(np.float64)
    counts = np.diff(stream.pac_offsets)
    m = counts.size
    values = stream.pac_values.astype(np.float64)
    row = np.repeat(np.arange(m), counts)
    means = np.divide(np.bincount(row, weights=values, minlength=m), counts,
                      out=np.zeros(m), where=counts > 0)
    values -= np.repeat(means[idx], counts)
    return pac0 - pac0[idx], pac1 - pac1[idx], values


def replay(
    stream: SensorStream,
    *,
    alpha: np.ndarray | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
    calibration_steps: Sequence[CalibrationStep] = (),
) -> ReplayResult:
    """Run the pipeline of fig. 3.6 over one sensor's samples.

    Args:
        stream: The sensor's samples.
        alpha: Temperature coefficients (one per electrode, counts per tdc count); None skips
            the temperature stage (the result says so in ``temperature_compensated``).
        config: Filter and normalization settings.
        calibration_steps: Steps of the calibration stage (identity when empty).

    Returns:
        Every stage's output, the normalization state and the offset resets.
    """
    a = None if alpha is None else check_alpha(alpha, stream.n_electrodes)
    k, n = stream.n_electrodes, len(stream)
    # Channel-major (k + 2) x n buffer, C order: rows 0..k-1 electrodes after eq. 3.6, then
    # pdc and tdc. One EMA call runs along contiguous memory; the n x k results are views.
    stage1 = np.empty((k + 2, n), dtype=np.float64)
    subtract_temperature_t(stream.electrodes, stream.tdc, a, out=stage1[:k])
    stage1[k] = stream.pdc
    stage1[k + 1] = stream.tdc
    stage2 = ema(stage1, config.ema_alpha, axis=1)
    temp_t, filt_t = stage1[:k], stage2[:k]
    filt_pdc, filt_tdc = stage2[k], stage2[k + 1]
    norm = normalize(filt_t.T, filt_pdc, t_ns=stream.t_ns, config=config)
    cal_e, cal_p = calibrate(norm.electrodes, norm.pdc, steps=calibration_steps)
    pac0, pac1, pac_values = tare_pac(stream, norm.offset_index)
    temp, filt = temp_t.T, filt_t.T
    _readonly(stage1, stage2, norm.electrodes, norm.pdc, norm.contact,
              norm.reset_indices, norm.manual_reset_indices, norm.auto_reset_indices,
              norm.offset_index, cal_e, cal_p, pac0, pac1, pac_values)
    return ReplayResult(
        sensor_id=stream.id,
        t_ns=stream.t_ns,
        raw_electrodes=stream.electrodes,
        raw_pdc=stream.pdc,
        raw_tdc=stream.tdc,
        temp_electrodes=temp,
        filtered_electrodes=filt,
        filtered_pdc=filt_pdc,
        filtered_tdc=filt_tdc,
        normalized_electrodes=norm.electrodes,
        normalized_pdc=norm.pdc,
        contact=norm.contact,
        offset_reset_indices=norm.reset_indices,
        manual_reset_indices=norm.manual_reset_indices,
        auto_reset_indices=norm.auto_reset_indices,
        offset_index=norm.offset_index,
        calibrated_electrodes=cal_e,
        calibrated_pdc=cal_p,
        normalized_pac0=pac0,
        normalized_pac1=pac1,
        normalized_pac_values=pac_values,
        temperature_compensated=a is not None,
        config=config,
    )


def replay_all(
    streams: Mapping[str, SensorStream],
    *,
    alphas: Mapping[str, np.ndarray | None] | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
    calibration_steps: Mapping[str, Sequence[CalibrationStep]] | None = None,
    workers: int | None = None,
) -> dict[str, ReplayResult]:
    """``replay`` for several sensors; sensors are independent and run in ``workers`` threads.

    The heavy numpy/scipy parts release the GIL, so threads overlap. One thread per sensor
    (default) lets the OS share the cores evenly (five sensors on two cores would otherwise
    leave one sensor running alone at the end). Same results as ``replay`` sensor by sensor.

    Args:
        streams: Streams by sensor id.
        alphas: Temperature coefficients by sensor id (missing or None: no compensation).
        config: Settings shared by all sensors.
        calibration_steps: Calibration-stage steps by sensor id.
        workers: Threads (default: one per sensor, at most 8); 1 runs serially.

    Returns:
        Results by sensor id, in the order of ``streams``.
    """
    alphas = alphas or {}
    steps = calibration_steps or {}

    def one(sid: str) -> ReplayResult:
        return replay(streams[sid], alpha=alphas.get(sid), config=config,
                      calibration_steps=steps.get(sid, ()))

    ids = list(streams)
    n_workers = workers if workers is not None else min(8, len(ids))
    if n_workers <= 1 or len(ids) <= 1:
        return {sid: one(sid) for sid in ids}
    with ThreadPoolExecutor(max_workers=n_workers) as pool:
        return dict(zip(ids, pool.map(one, ids), strict=True))


def contact_intervals(result: ReplayResult | BoolArray) -> list[tuple[int, int]]:
    """Sample index ranges ``[start, stop)`` where the normalization state is contact.

    Args:
        result: A replay result, or a boolean contact array.
    """
    c = np.asarray(result.contact if isinstance(result, ReplayResult) else result, dtype=bool)
    if c.size == 0:
        return []
    d = np.diff(c.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return [(int(s), int(e)) for s, e in zip(starts, stops, strict=True)]
