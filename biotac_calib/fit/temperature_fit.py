"""Temperature coefficients alpha_i of eq. 3.6 from an idle cold start (thesis 3.2.1, fig. 3.7-3.9).

Criterion: for each sensor and electrode, alpha_i is the value that leaves the compensated
electrode e'_i = e_i - tdc * alpha_i with the least change over the idle samples, i.e. the
least-squares slope of e_i against tdc with an intercept per input stream::

    alpha_i = sum((tdc - mean tdc) * (e_i - mean e_i)) / sum((tdc - mean tdc)^2)

(means per stream, idle samples only; raw counts, as eq. 3.6 is applied before the filter).
This minimizes the variance of e'_i about its mean.

Idle samples on a cold start: the normalization state machine (3.2.3) is run on the data, and
samples in its contact state are dropped together with a guard of HISTORY * SKIP samples on
both sides of every contact interval (the state flags a contact up to SKIP samples after it
starts, and the rise before that is not idle either). The machine re-takes its offset every
1.25 s while idle, so the slow warm-up drift passes as idle while a touch does not. Pass 1
runs it on the uncompensated data; pass 2 repeats idle detection with the pass-1 alpha (so
electrode drift cannot hold the machine in its contact state) and fits again.

Quality per electrode: ``residual_counts`` (RMS of e'_i about its per-stream mean on the idle
samples), ``r2`` (share of the electrode's idle variance explained by tdc; NaN for a flat
electrode), ``drift_before_counts`` / ``drift_after_counts`` (max - min of the 1-second means of
e_i and of e'_i over the idle samples, the drift eq. 3.6 leaves).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import FitError, UnknownSensorError, param
from biotac_calib.core.saved_runs import FIGURE_POINTS, SavedRun, saved_as, thin
from biotac_calib.ingest.quality import saturated_samples
from biotac_calib.ingest.recording import Recording, SensorStream
from biotac_calib.options import TemperatureOptions
from biotac_calib.options.pipeline_config import DEFAULT_CONFIG, PipelineConfig
from biotac_calib.pipeline.replay import contact_intervals, replay

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

MIN_TDC_RANGE = 30.0
"""Default smallest idle tdc range (counts) a fit accepts."""


@dataclass(frozen=True)
class SensorTemperatureFit:
    """The fit of one sensor.

    Attributes:
        sensor_id: Sensor id.
        alpha: Electrode counts per tdc count, k.
        residual_counts: RMS residual per electrode (counts), k.
        r2: Coefficient of determination per electrode, k (NaN for a flat electrode).
        drift_before_counts: Idle drift of the raw electrodes (max - min of 1 s means), k.
        drift_after_counts: The same after eq. 3.6 with ``alpha``, k.
        n_samples: Samples of the sensor over all inputs.
        n_idle: Idle samples used for the fit.
        tdc_range_counts: Largest idle tdc range (max - min) of one input stream.
        idle_masks: Per input stream, the idle samples used (in memory only: empty after
            ``TemperatureFit.load``).
        n_saturated: Samples left out for a saturated electrode or pdc (at 0 or 4095,
            ``biotac_calib.ingest.quality``); never idle.
    """

    sensor_id: str = field(metadata=saved_as(key=True))
    alpha: FloatArray
    residual_counts: FloatArray
    r2: FloatArray
    drift_before_counts: FloatArray
    drift_after_counts: FloatArray
    n_samples: int
    n_idle: int
    tdc_range_counts: float
    idle_masks: tuple[BoolArray, ...] = field(default=(), metadata={"saved": False})
    n_saturated: int = 0


@dataclass(frozen=True)
class CompensationTrace:
    """What fig. 3.7 / 3.9 draws for one sensor: its first input stream, thinned to
    ``FIGURE_POINTS`` samples by a constant stride.

    Attributes:
        t_s: Time since the stream's first sample (s).
        tdc: Raw tdc (counts).
        electrodes: Raw electrodes (counts), n x k.
        idle: The idle samples of the fit.
        pdc: Raw pdc (counts), the middle panel of fig. 3.7; empty for a run saved before
            the traces kept it.
    """

    t_s: FloatArray
    tdc: FloatArray
    electrodes: FloatArray
    idle: BoolArray
    pdc: FloatArray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def of(cls, stream: SensorStream, idle: BoolArray) -> CompensationTrace:
        sel = thin(len(stream), FIGURE_POINTS)
        return cls(t_s=(stream.t_ns[sel] - stream.t_ns[0]) / 1e9,
                   tdc=stream.tdc[sel].astype(np.float64),
                   electrodes=stream.electrodes[sel].astype(np.float64),
                   idle=np.asarray(idle, dtype=bool)[sel],
                   pdc=stream.pdc[sel].astype(np.float64))


@dataclass(frozen=True)
class TemperatureFit(SavedRun):
    """Fits of all sensors: the result of ``fit_temperature`` and ``fit_temperature_job``.

    Attributes:
        sensors: Fit by sensor id, in input order.
        time_window_ns: First and last sample time of the inputs.
        traces: Per sensor, what the compensation figure draws (``fit_temperature_job``
            fills it; empty from ``fit_temperature``).
        options: The options of the job that made it.
    """

    KIND: ClassVar[str] = "temperature"

    sensors: dict[str, SensorTemperatureFit] = field(
        metadata=saved_as(name="fit", meta="sensors", order="order"))
    time_window_ns: tuple[int, int]
    traces: dict[str, CompensationTrace] = field(
        default_factory=dict, metadata=saved_as(name="trace", keys_like="sensors"))
    options: TemperatureOptions = field(default_factory=TemperatureOptions)

    def summary_lines(self) -> list[str]:
        """One line of fit quality per sensor (what ``fit-temperature`` prints)."""
        lines = []
        for sid, f in self.sensors.items():
            r2 = f.r2[np.isfinite(f.r2)]
            lines.append(
                f"{sid}: alpha {f.alpha.min():.3f} .. {f.alpha.max():.3f} counts/tdc count, "
                f"residual median {np.median(f.residual_counts):.2f} counts, R^2 min "
                f"{(r2.min() if r2.size else float('nan')):.4f}, drift "
                f"{np.median(f.drift_before_counts):.1f} -> {np.median(f.drift_after_counts):.2f}"
                f" counts (median), idle {f.n_idle}/{f.n_samples} samples, tdc range "
                f"{f.tdc_range_counts:.0f}"
                + (f", {f.n_saturated} saturated samples left out" if f.n_saturated else ""))
        return lines

    def json_summary(self) -> dict[str, Any]:
        """The JSON ``fit-temperature`` prints: per sensor alpha and the fit's quality."""
        from biotac_calib.core.yamlio import json_floats

        return {"sensors": {
            sid: {"alpha": json_floats(f.alpha), "residual_counts": json_floats(f.residual_counts),
                  "r2": json_floats(f.r2), "drift_before_counts": json_floats(f.drift_before_counts),
                  "drift_after_counts": json_floats(f.drift_after_counts), "idle_samples": f.n_idle,
                  "samples": f.n_samples, "tdc_range_counts": f.tdc_range_counts}
            for sid, f in self.sensors.items()}}

    def notes(self) -> list[str]:
        """None: what the fit left out is in its summary lines."""
        return []

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The ``temperature`` section of every fitted sensor."""
        return {sid: {"temperature": temperature_section(f)} for sid, f in self.sensors.items()}



def idle_mask(
    stream: SensorStream,
    *,
    alpha: npt.ArrayLike | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
    guard_samples: int | None = None,
) -> BoolArray:
    """Samples the normalization state machine considers idle, minus a guard around contacts.

    Args:
        stream: The sensor's samples.
        alpha: Temperature coefficients to compensate with first (None: uncompensated).
        config: Pipeline settings.
        guard_samples: Samples dropped before and after each contact interval
            (default HISTORY * SKIP).

    Returns:
        Boolean mask, True = idle.
    """
    r = replay(stream, alpha=None if alpha is None else np.asarray(alpha, np.float64),
               config=config)
    guard = config.history * config.skip if guard_samples is None else int(guard_samples)
    mask = np.ones(len(stream), dtype=bool)
    for a, b in contact_intervals(r):
        mask[max(0, a - guard) : b + guard] = False
    return mask


def _bin_means(t_ns: npt.NDArray[np.int64], y: FloatArray, bin_ns: int = 1_000_000_000,
               min_count: int = 10) -> FloatArray:
    """Means of y (m x k) over time bins with at least ``min_count`` samples."""
    if y.shape[0] == 0:
        return np.zeros((0, y.shape[1]))
    b = ((t_ns - t_ns[0]) // bin_ns).astype(np.int64)
    counts = np.bincount(b)
    keep = counts >= min_count
    if not keep.any():
        return np.asarray(y.mean(axis=0, keepdims=True))
    sums = np.stack([np.bincount(b, weights=y[:, i], minlength=counts.size)
                     for i in range(y.shape[1])], axis=1)
    return np.asarray(sums[keep] / counts[keep, None])


def _drift(t_ns: npt.NDArray[np.int64], y: FloatArray) -> FloatArray:
    m = _bin_means(t_ns, y)
    if m.shape[0] == 0:
        return np.zeros(y.shape[1])
    return np.asarray(m.max(axis=0) - m.min(axis=0))


def _least_squares(
    sid: str, streams: Sequence[SensorStream], masks: Sequence[BoolArray], min_tdc_range: float
) -> tuple[FloatArray, FloatArray, FloatArray, int, float]:
    """Alpha, residual, R^2, idle count and tdc range; raises FitError on unusable data."""
    k = streams[0].n_electrodes
    sxx = 0.0
    sxy = np.zeros(k)
    syy = np.zeros(k)
    n_idle = 0
    tdc_range = 0.0
    centred: list[tuple[FloatArray, FloatArray]] = []
    for s, m in zip(streams, masks, strict=True):
        if not m.any():
            continue
        x = s.tdc[m].astype(np.float64)
        y = s.electrodes[m].astype(np.float64)
        tdc_range = max(tdc_range, float(x.max() - x.min()))
        xc = x - x.mean()
        yc = y - y.mean(axis=0)
        sxx += float(xc @ xc)
        sxy += xc @ yc
        syy += np.einsum("ij,ij->j", yc, yc)
        n_idle += x.shape[0]
        centred.append((xc, yc))
    if n_idle == 0:
        raise FitError(
            f"sensor {sid}: no idle samples (the normalization sees contact throughout); "
            "record the cold start without touching the sensor"
        )
    if tdc_range == 0.0:
        value = int(streams[0].tdc[masks[0]][0]) if masks[0].any() else int(streams[0].tdc[0])
        raise FitError(
            f"sensor {sid}: tdc is constant ({value} counts) over the idle samples, so alpha "
            "cannot be fitted; record a cold start (sensor unpowered ~30 min, then warm-up)"
        )
    if tdc_range < min_tdc_range:
        raise FitError(
            f"sensor {sid}: tdc changes by only {tdc_range:.0f} counts over the idle samples "
            f"(need >= {min_tdc_range:.0f}); record a longer cold start or lower {param('min_tdc_range')}"
        )
    alpha = sxy / sxx
    ss_res = np.zeros(k)
    for xc, yc in centred:
        r = yc - np.multiply.outer(xc, alpha)
        ss_res += np.einsum("ij,ij->j", r, r)
    residual = np.sqrt(ss_res / n_idle)
    with np.errstate(invalid="ignore", divide="ignore"):
        r2 = np.where(syy > 0, 1.0 - ss_res / np.where(syy > 0, syy, 1.0), np.nan)
    return alpha, residual, r2, n_idle, tdc_range


def fit_temperature(
    streams: Sequence[SensorStream] | Recording,
    *,
    sensors: Sequence[str] | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
    min_tdc_range: float = MIN_TDC_RANGE,
    guard_samples: int | None = None,
) -> TemperatureFit:
    """Fit eq. 3.6's alpha per sensor and electrode on idle cold-start samples.

    Streams with the same sensor id (several recordings of one hand) are fitted together,
    with one intercept per stream. See the module docstring for criterion and idle detection.
    Samples with a saturated electrode or pdc (``quality.saturated_samples``) are never idle:
    they are left out, counted in ``n_saturated``.

    Args:
        streams: Sensor streams, or a recording (all its sensors).
        sensors: Only these sensor ids (default all).
        config: Pipeline settings of the idle detection.
        min_tdc_range: Smallest idle tdc range (counts) to accept.
        guard_samples: Samples dropped around contacts (default HISTORY * SKIP).

    Returns:
        The fits, by sensor id.

    Raises:
        FitError: No sensors, a single sample, no idle samples, constant or too little tdc.
    """
    items = list(streams.sensors.values()) if isinstance(streams, Recording) else list(streams)
    groups: dict[str, list[SensorStream]] = {}
    for s in items:
        groups.setdefault(s.id, []).append(s)
    if sensors is not None:
        unknown = [sid for sid in sensors if sid not in groups]
        if unknown:
            raise UnknownSensorError(
                f"no sensor {', '.join(unknown)} in the input (sensors: "
                f"{', '.join(groups) or 'none'}); pick one with {param('sensors')}"
            )
        groups = {sid: groups[sid] for sid in sensors}
    if not groups:
        raise FitError("no BioTac sensor data to fit; check the recording with inspect")
    fits: dict[str, SensorTemperatureFit] = {}
    t_first, t_last = [], []
    for sid, group in groups.items():
        ks = {s.n_electrodes for s in group}
        if len(ks) != 1:
            raise FitError(f"sensor {sid}: inputs disagree on the electrode count ({sorted(ks)})")
        n_samples = sum(len(s) for s in group)
        if n_samples < 2:
            raise FitError(
                f"sensor {sid}: only {n_samples} sample(s); a temperature fit needs the "
                "warm-up of a cold start (minutes of idle data)"
            )
        usable = [~saturated_samples(s) for s in group]
        if not any(u.any() for u in usable):
            raise FitError(f"sensor {sid}: every sample has an electrode or pdc at 0 or 4095 "
                           "(saturated), nothing to fit; check the sensor, or leave it out "
                           f"with {param('sensors')}")
        masks = [idle_mask(s, config=config, guard_samples=guard_samples) & u
                 for s, u in zip(group, usable, strict=True)]
        alpha, *_ = _least_squares(sid, group, masks, min_tdc_range)
        masks = [idle_mask(s, alpha=alpha, config=config, guard_samples=guard_samples) & u
                 for s, u in zip(group, usable, strict=True)]
        alpha, residual, r2, n_idle, tdc_range = _least_squares(sid, group, masks, min_tdc_range)
        before = np.zeros(alpha.shape[0])
        after = np.zeros(alpha.shape[0])
        for s, m in zip(group, masks, strict=True):
            if m.sum() < 2:
                continue
            y = s.electrodes[m].astype(np.float64)
            comp = y - np.multiply.outer(s.tdc[m].astype(np.float64), alpha)
            before = np.maximum(before, _drift(s.t_ns[m], y))
            after = np.maximum(after, _drift(s.t_ns[m], comp))
        fits[sid] = SensorTemperatureFit(
            sensor_id=sid, alpha=alpha, residual_counts=residual, r2=r2,
            drift_before_counts=before, drift_after_counts=after, n_samples=n_samples,
            n_idle=n_idle, tdc_range_counts=tdc_range, idle_masks=tuple(masks),
            n_saturated=sum(int((~u).sum()) for u in usable),
        )
        t_first += [int(s.t_ns[0]) for s in group if len(s)]
        t_last += [int(s.t_ns[-1]) for s in group if len(s)]
    return TemperatureFit(sensors=fits, time_window_ns=(min(t_first), max(t_last)))


def temperature_section(fit: SensorTemperatureFit) -> dict[str, Any]:
    """The ``sensors.<id>.temperature`` section of the calibration file for one sensor."""
    return {
        "alpha": fit.alpha,
        "residual_counts": fit.residual_counts,
        "r2": [None if not np.isfinite(v) else float(v) for v in fit.r2.tolist()],
    }


def fit_temperature_job(
    recording: Recording | Sequence[Recording],
    options: TemperatureOptions = TemperatureOptions(),
    *,
    progress: Callable[[str], None] | None = None,
) -> TemperatureFit:
    """``biotac-calib fit-temperature`` as a library call: the fits plus the figure traces.

    Args:
        recording: One cold start, or several cold starts of one hand: fitted together, one
            alpha per electrode and one intercept per recording (``fit_temperature``), so the
            tdc ranges of all of them fit the slope. The figures trace the first.
        options: Sensors, tdc range, guard.
        progress: Told when the fit starts.

    Raises:
        FitError, UnknownSensorError: See ``fit_temperature``.
    """
    recordings = [recording] if isinstance(recording, Recording) else list(recording)
    for sid in options.sensors or ():
        for rec in recordings:
            rec.sensor(sid)  # an unknown id is a usage error naming the ids that exist
    if progress is not None:
        progress("temperature fit")
    streams = [s for rec in recordings for s in rec.sensors.values()]
    fit = fit_temperature(streams, sensors=options.sensors, min_tdc_range=options.min_tdc_range,
                          guard_samples=options.guard_samples)
    first = {sid: next(rec.sensors[sid] for rec in recordings if sid in rec.sensors)
             for sid in fit.sensors}
    traces = {sid: CompensationTrace.of(first[sid], f.idle_masks[0])
              for sid, f in fit.sensors.items()}
    return TemperatureFit(sensors=fit.sensors, time_window_ns=fit.time_window_ns,
                          traces=traces, options=options)
