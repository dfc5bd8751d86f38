"""``biotac-calib replay`` as a library job: options, the run, and what its figures draw.

``replay_job(recording, options, alphas=...)`` replays every chosen sensor (``replay_all``)
and keeps, besides the full stage arrays, a ``ReplayTrace`` per sensor: the series fig. 3.2/3.3
draws, thinned to ``FIGURE_POINTS``, with the contact intervals and offset resets at full
resolution. A ``ReplayRun`` saves the traces and the summary (not the stage arrays: those are
the exported table), so the figures redraw from the run folder alone.

Two kinds of contact intervals are reported per sensor: ``contacts_s``, contact() of
``pipeline.contact`` on the normalized pdc (onset and release as they happen, what a
controller uses), and ``state_contacts_s``, the normalization state machine's own (decided at
checkpoints, released by the offset reset after a full idle history). Both are (first, last
contact sample time) pairs in seconds from the recording start.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import OptionError, UsageError
from biotac_calib.core.saved_runs import (
    FIGURE_POINTS,
    SavedRun,
    dataclass_from_arrays,
    fields_to_arrays,
    saved_as,
    thin,
)
from biotac_calib.ingest.recording import Recording
from biotac_calib.options import STAGES, ReplayOptions  # noqa: F401  (also re-exported)
from biotac_calib.pipeline.replay import ReplayResult, contact_intervals, replay_all

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration

FloatArray = npt.NDArray[np.float64]



@dataclass(frozen=True)
class ReplayTrace:
    """What fig. 3.2/3.3 draws for one sensor.

    Attributes:
        sensor_id: The sensor.
        t_s: Times (s from the run's time origin), thinned.
        raw_electrodes, normalized_electrodes: n x k, thinned.
        raw_pdc, filtered_pdc, normalized_pdc: n, thinned.
        contacts_s: contact() intervals on the normalized pdc (first, last contact sample time
            in s), full resolution, c x 2.
        state_contacts_s: The normalization state machine's contact intervals, the same way.
        reset_t_s: Offset resets (s), full resolution (automatic, stuck-offset and manual).
        reset_pdc: Normalized pdc at those resets.
        auto_reset_t_s: The resets of a stuck offset among them (s).
        idle_pdc_median: Median normalized pdc over the state machine's idle samples, full
            resolution (NaN without idle samples).
        temperature_compensated: Whether the temperature stage ran.
    """

    sensor_id: str = field(metadata=saved_as(key=True))
    t_s: FloatArray
    raw_electrodes: FloatArray
    normalized_electrodes: FloatArray
    raw_pdc: FloatArray
    filtered_pdc: FloatArray
    normalized_pdc: FloatArray
    contacts_s: FloatArray
    state_contacts_s: FloatArray
    reset_t_s: FloatArray
    reset_pdc: FloatArray
    auto_reset_t_s: FloatArray
    idle_pdc_median: float = field(metadata=saved_as(array=True))
    temperature_compensated: bool = field(metadata=saved_as(array=True))

    @classmethod
    def of(cls, result: ReplayResult, *, t0_ns: int,
           touches: list[tuple[int, int]] | None = None) -> ReplayTrace:
        """The trace of ``result`` (``touches``: its ``touch_intervals``, if known)."""
        t = (result.t_ns - t0_ns) / 1e9
        sel = thin(len(result), FIGURE_POINTS)
        resets = result.offset_reset_indices
        idle = np.asarray(result.normalized_pdc)[~np.asarray(result.contact)]
        return cls(
            sensor_id=result.sensor_id, t_s=t[sel],
            raw_electrodes=np.asarray(result.raw_electrodes[sel], np.float64),
            normalized_electrodes=np.asarray(result.normalized_electrodes[sel], np.float64),
            raw_pdc=np.asarray(result.raw_pdc[sel], np.float64),
            filtered_pdc=np.asarray(result.filtered_pdc[sel], np.float64),
            normalized_pdc=np.asarray(result.normalized_pdc[sel], np.float64),
            contacts_s=_spans_s(t, touch_intervals(result) if touches is None else touches),
            state_contacts_s=_spans_s(t, contact_intervals(result)),
            reset_t_s=np.asarray(t[resets], np.float64),
            reset_pdc=np.asarray(result.normalized_pdc[resets], np.float64),
            auto_reset_t_s=np.asarray(t[result.auto_reset_indices], np.float64),
            idle_pdc_median=float(np.median(idle)) if idle.size else float("nan"),
            temperature_compensated=bool(result.temperature_compensated),
        )

    def to_arrays(self) -> dict[str, Any]:
        """Its entries (the scalars as 0-d arrays; the sensor id is its key, not saved)."""
        return fields_to_arrays(self)[0]

    @classmethod
    def from_arrays(cls, sensor_id: str, arrays: Mapping[str, np.ndarray]) -> ReplayTrace:
        return dataclass_from_arrays(cls, arrays, {}, key=sensor_id)


def touch_intervals(result: ReplayResult) -> list[tuple[int, int]]:
    """contact() (``pipeline.contact``, default thresholds) on the normalized pdc, as sample
    index ranges ``[start, stop)``."""
    from biotac_calib.pipeline.contact_detector import contact_states

    return contact_intervals(contact_states(result.normalized_pdc))


def _spans_s(t: FloatArray, intervals: list[tuple[int, int]]) -> FloatArray:
    """(first, last sample time) of each ``[start, stop)`` interval, c x 2."""
    return np.array([[t[a], t[b - 1]] for a, b in intervals], np.float64).reshape(-1, 2)


def _rounded(spans: FloatArray) -> list[list[float]]:
    return [[round(float(a), 6), round(float(b), 6)] for a, b in spans]


def replay_summary(result: ReplayResult, *, t0_ns: int,
                   touches: list[tuple[int, int]] | None = None) -> dict[str, Any]:
    """Contacts of contact() and of the state machine (s), offset resets, resets of a stuck
    offset (count and s) and the idle normalized pdc median of one sensor (``touches``: its
    ``touch_intervals``, if known)."""
    t = (result.t_ns - t0_ns) / 1e9
    idle = result.normalized_pdc[~result.contact]
    return {
        "contacts_s": _rounded(_spans_s(t, touch_intervals(result) if touches is None
                                        else touches)),
        "state_contacts_s": _rounded(_spans_s(t, contact_intervals(result))),
        "offset_resets": int(result.offset_reset_indices.size),
        "auto_resets": int(result.auto_reset_indices.size),
        "auto_reset_s": [round(float(t[i]), 6) for i in result.auto_reset_indices],
        "idle_pdc_median": round(float(np.median(idle)), 6) if idle.size else None,
    }


def summary_text(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The replay's summary as the command prints it: per sensor a line of counts, then each
    contact() interval (``contact``) and each state machine interval (``state``)."""
    lines = []
    for sid, s in summary.items():
        med = s["idle_pdc_median"]
        lines.append(f"{sid}: {len(s['contacts_s'])} contact(s), {len(s['state_contacts_s'])} "
                     f"of the state machine, {s['offset_resets']} offset reset(s) "
                     f"({s['auto_resets']} of a stuck offset), idle pdc median "
                     f"{'n/a' if med is None else f'{med:.2f}'} counts")
        for key, what in (("contacts_s", "contact"), ("state_contacts_s", "state  ")):
            lines += [f"    {what} {a:9.3f} s .. {b:9.3f} s" for a, b in s[key]]
    return "".join(line + "\n" for line in lines)


def auto_reset_notes(summary: Mapping[str, Mapping[str, Any]], *, pushes: int) -> list[str]:
    """One warning per reset of a stuck offset: the sensor and the time."""
    return [f"warning: {sid}: stuck offset reset at {ts:.3f} s (the pdc was back at rest for "
            f"{pushes} history pushes in a row while the electrodes stayed off their offset; "
            "situation 5 of the thesis, which leaves it to a manual reset)"
            for sid, s in summary.items() for ts in s.get("auto_reset_s", ())]


@dataclass(frozen=True)
class ReplayRun(SavedRun):
    """The result of ``replay_job``.

    Attributes:
        t0_ns: Time origin of every time in seconds (the recording start).
        traces: Per sensor, what its figure draws.
        summary: Per sensor, ``replay_summary``: ``contacts_s`` (contact()),
            ``state_contacts_s`` (the state machine), ``offset_resets``, ``auto_resets`` and
            ``auto_reset_s`` (resets of a stuck offset), ``idle_pdc_median``.
        options: The job's options.
        results: The full replays (in memory only; empty after ``load``).
    """

    KIND: ClassVar[str] = "replay"

    t0_ns: int
    traces: dict[str, ReplayTrace] = field(metadata=saved_as(name="trace", order="order"))
    summary: dict[str, dict[str, Any]] = field(metadata=saved_as(keys_like="traces"))
    options: ReplayOptions = field(default_factory=ReplayOptions)
    results: dict[str, ReplayResult] = field(default_factory=dict, repr=False,
                                             metadata={"saved": False})

    def notes(self) -> list[str]:
        """Warnings worth telling the user: each reset of a stuck offset (sensor and time)."""
        return auto_reset_notes(self.summary, pushes=self.options.auto_reset_pushes)

    def summary_lines(self) -> list[str]:
        """The text ``replay`` prints (``summary_text``)."""
        return summary_text(self.summary).splitlines()

    def json_summary(self, *, notes: list[str] | None = None) -> dict[str, Any]:
        """The JSON ``replay`` prints: ``summary`` by sensor, and the notes (the command's
        ``notes`` as it said them, else the run's own)."""
        return {"sensors": self.summary, "notes": self.notes() if notes is None else notes}

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """None: a replay writes no calibration."""
        return {}



def recording_duration_s(recording: Recording) -> float:
    """Seconds from the recording's start to its last sample of any stream."""
    t0 = int(recording.start_ns)
    lasts = [int(s.t_ns[-1]) for s in recording.sensors.values() if len(s)]
    if recording.wrench is not None and len(recording.wrench):
        lasts.append(int(recording.wrench.t_ns[-1]))
    lasts += [int(t.t_ns[-1]) for t in recording.tags.values() if len(t)]
    return (max(lasts, default=t0) - t0) / 1e9


def replay_job(
    recording: Recording,
    options: ReplayOptions = ReplayOptions(),
    *,
    alphas: Mapping[str, FloatArray | None] | None = None,
    calibration: Calibration | None = None,
    progress: Callable[[str], None] | None = None,
) -> ReplayRun:
    """Replay the pipeline of fig. 3.6 over the chosen sensors of a recording.

    Args:
        recording: The recording.
        options: Sensors, stages and pipeline settings.
        alphas: Temperature coefficients by sensor id (missing or None: no compensation).
        calibration: The calibration whose stored sections the calibration stage applies
            (an ``electrodes`` section: the calibrated electrode values of 3.4.4).
        progress: Called with the name of each step as it starts.

    Raises:
        UnknownSensorError: A sensor id the recording does not have.
        OptionError: A reset time outside the recording.
        UsageError: No plugged-in sensor.
    """
    ids = list(options.sensors) if options.sensors else list(recording.sensors)
    streams = {sid: recording.sensor(sid) for sid in ids}
    if not streams:
        raise UsageError("the recording has no plugged-in BioTac sensor to replay")
    t0 = int(recording.start_ns)
    if options.reset_at_s:
        duration_s = recording_duration_s(recording)
        outside = [s for s in options.reset_at_s if not 0.0 <= s <= duration_s]
        if outside:
            raise OptionError("reset_at_s", f"{outside[0]:g}: outside the recording (0 .. "
                                            f"{duration_s:.3f} s from its start); give a time "
                                            "in that span")
    if progress is not None:
        progress("replay")
    from biotac_calib.pipeline.electrode_stage import steps_from_sections

    steps = ({sid: steps_from_sections(calibration.sensors.get(sid)) for sid in streams}
             if calibration is not None else None)
    results = replay_all(streams, alphas=alphas or {}, config=options.config(t0),
                         calibration_steps=steps)
    touches = {sid: touch_intervals(r) for sid, r in results.items()}  # once per sensor
    return ReplayRun(
        t0_ns=t0,
        traces={sid: ReplayTrace.of(r, t0_ns=t0, touches=touches[sid])
                for sid, r in results.items()},
        summary={sid: replay_summary(r, t0_ns=t0, touches=touches[sid])
                 for sid, r in results.items()},
        options=options, results=results,
    )


def checked_alphas(
    recording: Recording,
    options: ReplayOptions,
    calibration: Calibration | None,
    *,
    source: str = "the calibration file",
) -> tuple[dict[str, FloatArray | None], list[str]]:
    """The temperature alphas of the sensors to replay, checked against the recording, and
    notes on the sensors that have none.

    Raises:
        CalibrationFileError: A file for other sensors, or alphas for another electrode count.
        UnknownSensorError: A sensor id the recording does not have.
    """
    from biotac_calib.calibration import temperature_alphas

    ids = list(options.sensors) if options.sensors else list(recording.sensors)
    streams = {sid: recording.sensor(sid) for sid in ids}
    alphas, notes = temperature_alphas(calibration, {sid: s.n_electrodes
                                                     for sid, s in streams.items()},
                                       source=source)
    if calibration is not None:
        applied = {sid: calibration.section(sid, "electrodes") for sid in ids}
        done = [f"{sid} electrodes ({sec.get('method', '?')})" for sid, sec in applied.items()
                if isinstance(sec, Mapping)]
        with_alpha = [sid for sid, a in alphas.items() if a is not None]
        notes.append(f"{source} applied: temperature for {', '.join(with_alpha) or 'none'}; "
                     "calibration stage: " + (", ".join(done) if done else
                                              "none (no electrodes section: the normalized "
                                              "values pass through)"))
    return alphas, notes
