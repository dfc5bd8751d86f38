"""The exponent sweep of one probe recording as a library job (``biotac-calib sweep-exponent``).

``sweep_job(recording, rig, options)`` computes the ground truth of the probed sensor, replays
its pipeline, scores eq. 3.8 and eq. 3.11 over the exponent grid (``fit.exponent``) and keeps
every array its figures (3.18-3.20) and tables draw from in a ``SweepRun``, which saves into a
run folder and loads back without the recording.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.saved_runs import SavedRun, saved_as
from biotac_calib.fit.exponent import (
    SweepResult,
    errors_at,
    exponent_grid,
    sweep_exponent,
)
from biotac_calib.jobs.replay_job import ReplayTrace
from biotac_calib.options import SweepOptions

if TYPE_CHECKING:
    from biotac_calib.groundtruth import Rig, Truth
    from biotac_calib.ingest.recording import Recording, TagPoses
    from biotac_calib.pipeline.replay import ReplayResult

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class SweepRun(SavedRun):
    """A sweep over one recording: what its figures and tables draw, and the options.

    Attributes:
        result: The sweep.
        electrodes_norm: Normalized electrodes of the scored samples, m x 19.
        contact_mm: Their true contacts, m x 3.
        press_id: Their presses, m.
        best_errors_mm: Per method, the scored samples' errors at its best exponent (mm).
        counts: The ground truth's sample counts (``Truth.counts``).
        presses: Presses the ground truth found.
        presses_csv: ``presses.csv`` (``Truth.presses_csv``).
        replay: What the replay figure of the probed sensor draws.
        options: The job's options (defaults when made by ``sweep_recording``).
        truth: The ground truth (in memory only; None after ``load``).
        replay_result: The full replay the sweep was scored on (in memory only).
    """

    KIND: ClassVar[str] = "sweep"

    result: SweepResult
    electrodes_norm: FloatArray
    contact_mm: FloatArray
    press_id: IntArray
    best_errors_mm: dict[str, FloatArray] = field(metadata=saved_as(keys_like="result.methods"))
    counts: dict[str, int]
    presses: int
    presses_csv: str
    replay: ReplayTrace = field(metadata=saved_as(key_meta="replay_sensor"))
    options: SweepOptions = field(default_factory=SweepOptions)
    truth: Truth | None = field(default=None, repr=False, metadata={"saved": False})
    replay_result: ReplayResult | None = field(default=None, repr=False,
                                               metadata={"saved": False})

    @classmethod
    def of(cls, *, truth: Truth, result: SweepResult, electrodes_norm: FloatArray,
           contact_mm: FloatArray, press_id: IntArray, replay: ReplayResult,
           options: SweepOptions | None = None) -> SweepRun:
        """A run from the job's parts; the errors at the best exponents are computed once."""
        best = {name: errors_at(electrodes_norm, contact_mm, m.best_n, methods=(name,),
                                radius_mm=result.radius_mm)[name]
                for name, m in result.methods.items()}
        t0 = int(replay.t_ns[0]) if len(replay) else 0
        return cls(result=result, electrodes_norm=electrodes_norm, contact_mm=contact_mm,
                   press_id=press_id, best_errors_mm=best, counts=dict(truth.counts),
                   presses=len(truth.presses), presses_csv=truth.presses_csv(),
                   replay=ReplayTrace.of(replay, t0_ns=t0),
                   options=options or SweepOptions(), truth=truth, replay_result=replay)

    @property
    def temperature_compensated(self) -> bool:
        """Whether the pipeline subtracted the temperature (alpha given)."""
        return self.replay.temperature_compensated

    def errors_at_best(self) -> dict[str, FloatArray]:
        """Per-sample errors of each method at its own best exponent."""
        return self.best_errors_mm

    def notes(self) -> list[str]:
        """What the ground truth dropped and why, for the user."""
        c, o = self.counts, self.options
        notes = [f"ground truth: {c['samples']} tactile samples, {self.presses} presses, "
                 f"{c['valid']} valid; dropped: {c['outside_overlap']} outside the common time "
                 f"span, {c['tag_gap']} in tag gaps, {c['wrench_gap']} in wrench gaps, "
                 f"{c['off_surface']} with the tip > {o.max_offset_mm:g} mm off the skin, "
                 f"{c['below_force']} below {o.min_force_n:g} N in presses"]
        if self.result.dropped_undefined:
            notes.append(f"{self.result.dropped_undefined} samples have no estimate (no "
                         "negative electrode) and are not scored")
        return notes

    def json_summary(self, *, outputs: list[Path] | None = None) -> dict[str, Any]:
        """The JSON ``sweep-exponent`` prints: the result's summary, drops, sensor, outputs."""
        summary: dict[str, Any] = dict(self.result.summary())
        dropped: dict[str, Any] = {k: self.counts[k] for k in (
            "outside_overlap", "tag_gap", "wrench_gap", "off_surface", "below_force")}
        dropped["undefined"] = self.result.dropped_undefined
        summary["dropped"] = dropped
        summary["sensor"] = self.options.sensor
        out: dict[str, str] = {}
        for p in outputs or []:
            key = ("calibration" if p.suffix == ".yaml" and p.name != "options.yaml"
                   else p.stem if p.suffix == ".png" else p.name.replace(".", "_"))
            out[key] = str(p)
        summary["outputs"] = out
        return summary

    def summary_lines(self) -> list[str]:
        """The text ``sweep-exponent`` prints."""
        res, grid = self.result, self.result.exponents
        lines = [f"sensor {self.options.sensor}: {res.samples} samples scored in {res.presses} "
                 f"presses (exponents {grid[0]:g} .. {grid[-1]:g}, {grid.size} values)"]
        for name, m in res.methods.items():
            held = (f"; held-out {m.heldout_mean_mm:.2f} mm ({res.folds} press folds)"
                    if np.isfinite(m.heldout_mean_mm) else "")
            lines.append(f"  {name:<9} best n = {m.best_n:g}: mean {m.best_mean_mm:.2f} mm, "
                         f"median {m.best_median_mm:.2f} mm, p95 {m.best_p95_mm:.2f} mm{held}")
        return lines

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The probed sensor's ``contact`` section (the winning method and its exponent)."""
        return {self.options.sensor: {"contact": contact_section(self.result)}}

    def calibration_line(self, path: Path) -> str:
        """Where the calibration went and what it holds now."""
        win = self.result.winner
        return (f"calibration: {path} (contact: {win}, n = "
                f"{self.result.methods[win].best_n:g})")


def sweep_recording(
    recording: Recording,
    rig: Rig,
    *,
    sensor_id: str = "ff",
    alpha: npt.ArrayLike | None = None,
    tags: Mapping[int, TagPoses] | None = None,
    exponents: npt.ArrayLike | None = None,
    min_force_n: float = 0.3,
    max_offset_mm: float = 5.0,
    folds: int = 5,
    seed: int = 0,
) -> SweepRun:
    """Ground truth, pipeline replay and exponent sweep of one probe recording.

    Args:
        recording: The probe session.
        rig: Its rig.
        sensor_id: The probed BioTac.
        alpha: Temperature coefficients of that sensor (None: no temperature stage).
        tags: Tag poses to use instead of the recording's (e.g. from camera images).
        exponents: Grid (default 0.1 .. 5.0 step 0.1).
        min_force_n: Least force of a scored sample (and press threshold).
        max_offset_mm: Tip-to-skin limit while pressing.
        folds: Press folds of the held-out score.
        seed: Seed of the press permutation.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No sample to score.
    """
    from biotac_calib.fit.probe_samples import probe_samples

    samples = probe_samples(recording, rig, sensor_id=sensor_id, alpha=alpha, tags=tags,
                            min_force_n=min_force_n, max_offset_mm=max_offset_mm)
    e, c_mm, press = samples.electrodes, samples.contact_mm, samples.press_id
    result = sweep_exponent(e, c_mm, press, exponents=exponents,
                            radius_mm=rig.biotac_radius_m * 1000.0, folds=folds, seed=seed)
    m = result.scored_mask
    assert samples.truth is not None and samples.replay is not None
    return SweepRun.of(truth=samples.truth, result=result, electrodes_norm=e[m],
                       contact_mm=c_mm[m], press_id=press[m], replay=samples.replay)


def contact_section(result: SweepResult) -> dict[str, Any]:
    """The ``sensors.<id>.contact`` section: the winning method, its best exponent, the radius,
    and under ``methods`` each method's best exponent and its mean error (mm)."""
    win = result.methods[result.winner]
    return {
        "method": result.winner,
        "exponent": round(float(win.best_n), 6),
        "radius_mm": round(float(result.radius_mm), 6),
        "methods": {
            name: {"exponent": round(float(m.best_n), 6),
                   "mean_error_mm": round(float(m.best_mean_mm), 4)}
            for name, m in sorted(result.methods.items())
        },
    }


def sweep_job(
    recording: Recording,
    rig: Rig,
    options: SweepOptions = SweepOptions(),
    *,
    alpha: npt.ArrayLike | None = None,
    tags: Mapping[int, TagPoses] | None = None,
    progress: Callable[[str], None] | None = None,
) -> SweepRun:
    """``biotac-calib sweep-exponent`` as a library call.

    Args:
        recording: The probe session.
        rig: Its rig.
        options: Sensor, grid, force and offset limits, folds and seed.
        alpha: Temperature coefficients of the sensor (None: no temperature stage).
        tags: Tag poses to use instead of the recording's (e.g. detected in camera images).
        progress: Called with the name of each step as it starts.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No sample to score, or the probe did not press the sensor.
    """
    if progress is not None:
        progress("ground truth and exponent sweep")
    run = sweep_recording(recording, rig, sensor_id=options.sensor, alpha=alpha, tags=tags,
                          exponents=exponent_grid(options.n_min, options.n_max, options.n_step),
                          min_force_n=options.min_force_n, max_offset_mm=options.max_offset_mm,
                          folds=options.folds, seed=options.seed)
    return dataclasses.replace(run, options=options)


