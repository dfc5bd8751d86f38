"""``biotac-calib fit-pdc`` as a library job: ground truth, pdc transfers, eq. 3.14 on the fit.

``fit_pdc_job(recording, rig, options)`` takes the probe samples (``fit.samples``), fits the
knee and the 19 transfer functions (``fit.pdc``) and applies eq. 3.14 (``force``) at the true
contact and, when the calibration holds a ``contact`` section, at the estimated one. The
``PdcRun`` keeps every array the figures (3.24-3.27) draw from and saves into a run folder.
The forces here are scored on the samples the lines were fitted on; ``evaluate`` holds
presses out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.saved_runs import SavedRun
from biotac_calib.fit.pdc_fit import PdcFit, blend_slopes, fit_pdc, pdc_section
from biotac_calib.options import PdcOptions

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording, TagPoses

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

def _json_safe(value: Any) -> Any:
    """NaN and infinities as None, recursively (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


@dataclass(frozen=True)
class PdcRun(SavedRun):
    """A pdc fit over one recording: what its figures and tables draw, and the options.

    Attributes:
        fit: The knee and the transfers.
        t_ns: Sample times, m.
        force_n: True normal force, m (N).
        pdc: Normalized pdc, m (counts).
        contact_mm: True contacts, m x 3.
        press_id: Press of each sample, m.
        electrode: 0-based electrode nearest the true contact, m.
        idw_true_n: Eq. 3.14 at the true contact, m (N).
        idw_estimated_n: Eq. 3.14 at the estimated contact, m (N; NaN without estimate), or
            None when no contact section was given.
        contact: The contact section the estimate used (method, exponent), or None.
        counts: The ground truth's sample counts.
        presses: Presses the ground truth found.
        options: The job's options.
    """

    KIND: ClassVar[str] = "pdc"

    fit: PdcFit
    t_ns: IntArray
    force_n: FloatArray
    pdc: FloatArray
    contact_mm: FloatArray
    press_id: IntArray
    electrode: IntArray
    idw_true_n: FloatArray
    idw_estimated_n: FloatArray | None
    contact: dict[str, Any] | None
    counts: dict[str, int]
    presses: int
    options: PdcOptions = field(default_factory=PdcOptions)

    def section(self) -> dict[str, Any]:
        """The ``sensors.<id>.pdc`` section."""
        return pdc_section(self.fit)

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The probed sensor's ``pdc`` section."""
        return {self.options.sensor: {"pdc": self.section()}}

    def force_errors(self) -> dict[str, dict[str, dict[str, Any]]]:
        """Eq. 3.14 errors (``force.force_error_summary``) at the true and, if any, the
        estimated contact, over the linear range (force <= knee) and over all forces."""
        from biotac_calib.evaluate.error_stats import force_error_summary

        lin = self.force_n <= self.fit.linear_max_newton
        out = {}
        for name, est in (("idw_true_contact", self.idw_true_n),
                          ("idw_estimated_contact", self.idw_estimated_n)):
            if est is not None:
                out[name] = {"linear": force_error_summary(est[lin], self.force_n[lin]),
                             "all": force_error_summary(est, self.force_n)}
        return out

    def notes(self) -> list[str]:
        """What the ground truth dropped, and where the fit fell back, for the user."""
        c, o, f = self.counts, self.options, self.fit
        notes = [f"ground truth: {c['samples']} tactile samples, {self.presses} presses, "
                 f"{c['valid']} valid; dropped: {c['off_surface']} with the tip > "
                 f"{o.max_offset_mm:g} mm off the skin, {c['below_force']} below "
                 f"{o.min_force_n:g} N in presses"]
        if f.knee_source == "thesis":
            notes.append(f"the data place no knee inside {o.knee_min_n:g}..{o.knee_max_n:g} N: "
                         f"the linear range ends at the thesis' {f.linear_max_newton:g} N")
        elif f.knee_source == "regions":
            notes.append("some electrode locations have fewer than "
                         f"{o.min_samples} samples: the knee was found with one gain per region "
                         "(thesis fig. 3.25)")
        fallback = f.fallbacks()
        if fallback:
            notes.append(f"electrodes {', '.join(map(str, fallback))} have fewer than "
                         f"{o.min_samples} samples below {f.fit_max_newton:.2f} N: they take "
                         "their region's transfer (thesis fig. 3.25)")
        return notes

    def summary_lines(self) -> list[str]:
        """The text ``fit-pdc`` prints."""
        f = self.fit
        lines = [f"sensor {self.options.sensor}: {self.force_n.size} samples in "
                 f"{np.unique(self.press_id).size} presses; knee {f.linear_max_newton:.2f} N "
                 f"({f.knee_source}), lines fitted on {f.min_force_n:.2f}..{f.fit_max_newton:.2f} N",
                 "  electrode  counts/N  samples  rmse N  source"]
        for i in range(f.gain_counts_per_n.size):
            rmse = f.rmse_newton[i]
            lines.append(f"  E{i + 1:<8} {f.gain_counts_per_n[i]:8.1f} {int(f.samples[i]):8d} "
                         f"{rmse:7.3f}  {f.source[i]}" if np.isfinite(rmse) else
                         f"  E{i + 1:<8} {f.gain_counts_per_n[i]:8.1f} {int(f.samples[i]):8d} "
                         f"{'-':>7}  {f.source[i]}")
        for name, ranges in self.force_errors().items():
            for rng, s in ranges.items():
                lines.append(f"  {name} ({rng}, on the fitted samples): mean "
                             f"{s['mean_abs_error_n']:.3f} N, median {s['median_abs_error_n']:.3f}"
                             f" N, RMSE {s['rmse_n']:.3f} N, p95 {s['p95_abs_error_n']:.3f} N")
        return lines

    def json_summary(self, *, outputs: list[Path] | None = None) -> dict[str, Any]:
        """The JSON ``fit-pdc`` prints: the section, the eq. 3.14 errors, the outputs."""
        return _json_safe({"sensor": self.options.sensor, "samples": int(self.force_n.size),
                           "presses": int(np.unique(self.press_id).size), "pdc": self.section(),
                           "force": self.force_errors(),
                           "outputs": [str(p) for p in outputs or []]})


def pdc_run(samples: ProbeSamples, options: PdcOptions | None = None, *,
            contact: Mapping[str, Any] | None = None,
            nearest: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]] | None = None
            ) -> PdcRun:
    """Fit and score eq. 3.14 on probe samples already taken (``fit.samples.probe_samples``).

    Args:
        samples: The probe samples.
        options: ``min_samples``, the knee grid and ``linear_fraction`` are used here
            (default ``PdcOptions()``).
        contact: A ``contact`` calibration section: eq. 3.14 also at its estimated contact.
        nearest: The 3 electrodes nearest each sample's true contact, if the caller has them
            (``force.idw_neighbours(samples.contact_mm)``); else they are found here.
    """
    from biotac_calib.estimators.force_idw import (
        estimated_contact,
        idw_neighbours,
        idw_of_nearest,
        normal_force_idw,
    )

    options = options or PdcOptions()
    # once: the fit's assignment and eq. 3.14's
    idx, dist = idw_neighbours(samples.contact_mm) if nearest is None else nearest
    fit = fit_pdc(samples, min_samples=options.min_samples, knee_grid_n=options.knee_grid(),
                  linear_fraction=options.linear_fraction, electrode=idx[:, 0])
    est = None
    if contact is not None:
        # the runtime blends the slopes at the contact it estimates: fit them for that
        at = estimated_contact(samples.electrodes, contact)
        fit = blend_slopes(fit, samples.pdc, samples.normal_force_n, at, contact)
        section = pdc_section(fit)
        est = normal_force_idw(samples.pdc, at, section, contact=contact)
    else:
        section = pdc_section(fit)
    presses = len(samples.truth.presses) if samples.truth is not None else int(
        np.unique(samples.press_id).size)
    return PdcRun(fit=fit, t_ns=np.asarray(samples.t_ns), force_n=samples.normal_force_n,
                  pdc=samples.pdc, contact_mm=samples.contact_mm, press_id=samples.press_id,
                  electrode=idx[:, 0],
                  idw_true_n=idw_of_nearest(samples.pdc, idx, dist, section),
                  idw_estimated_n=est,
                  contact=None if contact is None else {
                      k: contact[k] for k in ("method", "exponent", "radius_mm") if k in contact},
                  counts=dict(samples.counts), presses=presses, options=options)


def fit_pdc_job(
    recording: Recording,
    rig: Rig,
    options: PdcOptions | None = None,
    *,
    alpha: npt.ArrayLike | None = None,
    contact: Mapping[str, Any] | None = None,
    tags: Mapping[int, TagPoses] | None = None,
    progress: Callable[[str], None] | None = None,
) -> PdcRun:
    """``biotac-calib fit-pdc`` as a library call.

    Args:
        recording: The probe session.
        rig: Its rig.
        options: Sensor, force and offset limits, ``min_samples``, knee grid (default
            ``PdcOptions()``).
        alpha: Temperature coefficients of the sensor (None: no temperature stage).
        contact: The calibration's ``contact`` section (eq. 3.14 also at the estimated
            contact), or None.
        tags: Tag poses to use instead of the recording's (e.g. detected in camera images).
        progress: Called with the name of each step as it starts.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No sample, too few in the linear range, or the probe did not press the sensor.
    """
    from biotac_calib.fit.probe_samples import probe_samples

    options = options or PdcOptions()
    if progress is not None:
        progress("ground truth")
    samples = probe_samples(recording, rig, sensor_id=options.sensor, alpha=alpha, tags=tags,
                            min_force_n=options.min_force_n, max_offset_mm=options.max_offset_mm)
    if progress is not None:
        progress("pdc transfer functions")
    return pdc_run(samples, options, contact=contact)
