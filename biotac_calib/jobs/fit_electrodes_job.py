"""The electrode calibration of one recording as a library job (``biotac-calib fit-electrodes``).

``fit_electrodes_job(recording, rig, options)`` takes the probed sensor's ground-truth samples
(``fit.samples.probe_samples``) and fits the chosen method of 3.4.4 (``fit.electrodes``); the
minimum method needs no rig (``rig=None``): its minima come from every contact sample of the
sensor's pipeline replay, so it is the same with or without a rig. The ``ElectrodeRun`` keeps
the fit and what fig. 3.21 draws, saves into a run folder and loads back without the recording.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import FitError, UsageError, param
from biotac_calib.core.geometry import N_ELECTRODES
from biotac_calib.core.saved_runs import SavedRun
from biotac_calib.fit.electrode_fit import (
    ElectrodeFit,
    assign_electrodes,
    electrode_minima,
    electrode_section,
    fit_electrodes,
    fit_targets,
)
from biotac_calib.options import ElectrodeOptions

if TYPE_CHECKING:
    from biotac_calib.fit.probe_samples import ProbeSamples
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

@dataclass(frozen=True)
class ElectrodeRun(SavedRun):
    """An electrode calibration of one recording: the fit, what its figures draw, the options.

    Attributes:
        fit: The calibration (19 electrodes).
        assigned: Per ground-truth sample, the electrode (0-based) nearest its true contact, m
            (m = 0 without a rig).
        assigned_value: That electrode's normalized value, m (counts).
        target_force_n: The force it was fitted to (absolute: normal force; partial: eq. 3.12;
            minimum: normal force), m.
        normal_force_n: True normal force, m.
        press_id: Press of each sample, m.
        contact_mm: True contacts, m x 3.
        minima_samples: Contact samples of the replay the minima were taken over (minimum).
        counts: The ground truth's sample counts (empty without a rig).
        presses: Presses the ground truth found (0 without a rig).
        options: The job's options.
    """

    KIND: ClassVar[str] = "electrodes"

    fit: ElectrodeFit
    assigned: IntArray
    assigned_value: FloatArray
    target_force_n: FloatArray
    normal_force_n: FloatArray
    press_id: IntArray
    contact_mm: FloatArray
    minima_samples: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    presses: int = 0
    options: ElectrodeOptions = field(default_factory=ElectrodeOptions)

    def section(self) -> dict[str, Any]:
        """The ``sensors.<id>.electrodes`` section."""
        return electrode_section(self.fit)

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The probed sensor's ``electrodes`` section."""
        return {self.options.sensor: {"electrodes": self.section()}}

    def flagged(self) -> list[int]:
        """Electrodes (1-based) left uncalibrated for too few samples."""
        return [int(i) + 1 for i in np.flatnonzero(~self.fit.calibrated)]

    def notes(self) -> list[str]:
        """What the user should know: drops of the ground truth, flagged electrodes."""
        notes: list[str] = []
        c, o = self.counts, self.options
        if c:
            notes.append(f"ground truth: {c['samples']} tactile samples, {self.presses} presses, "
                         f"{c['valid']} valid; dropped {c['below_force']} below "
                         f"{o.min_force_n:g} N in presses, {c['off_surface']} with the tip > "
                         f"{o.max_offset_mm:g} mm off the skin")
        flagged = self.flagged()
        if flagged:
            few = ", ".join(f"E{i} ({int(self.fit.samples[i - 1])})" for i in flagged)
            notes.append(f"left uncalibrated (fewer than {self.fit.min_samples} samples, or "
                         f"never pressed): {few}; press there more or lower "
                         f"{param('min_samples')}")
        return notes

    def electrode_rows(self) -> list[dict[str, Any]]:
        """Per electrode: number, calibrated, samples, residual (N), domain, minimum."""
        f = self.fit

        def num(x: float) -> float | None:
            return None if not np.isfinite(x) else round(float(x), 6)

        return [{"electrode": i + 1, "calibrated": bool(f.calibrated[i]),
                 "samples": int(f.samples[i]), "residual_n": num(f.residual_n[i]),
                 "domain_lo": num(f.domain[i, 0]), "domain_hi": num(f.domain[i, 1]),
                 "minimum": num(f.minima[i])} for i in range(N_ELECTRODES)]

    def csv_text(self) -> str:
        """``electrodes.csv``: one row per electrode, fixed precision, empty where undefined."""
        lines = ["electrode,calibrated,samples,residual_n,domain_lo,domain_hi,minimum"]
        for r in self.electrode_rows():
            cells = ["" if r[k] is None else f"{r[k]:.6f}"
                     for k in ("residual_n", "domain_lo", "domain_hi", "minimum")]
            lines.append(f"{r['electrode']},{str(r['calibrated']).lower()},{r['samples']},"
                         + ",".join(cells))
        return "\n".join(lines) + "\n"

    def summary_lines(self) -> list[str]:
        """The text ``fit-electrodes`` prints."""
        f, o = self.fit, self.options
        src = (f"{self.assigned.size} samples in {self.presses} presses (forces >= "
               f"{o.min_force_n:g} N)" if f.polynomial
               else f"{self.minima_samples} contact samples of the replay")
        lines = [f"sensor {o.sensor}: {f.method} calibration, {int(f.calibrated.sum())} of "
                 f"{N_ELECTRODES} electrodes calibrated from {src}"]
        if f.polynomial and f.calibrated.any():
            r = f.residual_n[f.calibrated]
            worst = int(np.flatnonzero(f.calibrated)[np.argmax(r)]) + 1
            lines.append(f"  degree {f.degree} transfer functions: residual median "
                         f"{np.median(r):.3f} N, largest {r.max():.3f} N (E{worst})")
        elif f.calibrated.any():
            m = f.minima[f.calibrated]
            lines.append(f"  minima {m.min():.0f} .. {m.max():.0f} counts (eq. 3.13: e / |e_min|)")
        return lines

    def json_summary(self, *, outputs: list[Path] | None = None) -> dict[str, Any]:
        """The JSON ``fit-electrodes`` prints."""
        return {"sensor": self.options.sensor, "method": self.fit.method,
                "samples": int(self.assigned.size), "presses": self.presses,
                "minima_samples": self.minima_samples,
                "calibrated": int(self.fit.calibrated.sum()), "flagged": self.flagged(),
                "electrodes": self.electrode_rows(),
                "outputs": [str(p) for p in outputs or []]}


def _empty_samples() -> dict[str, Any]:
    return {"assigned": np.zeros(0, np.int64), "assigned_value": np.zeros(0),
            "target_force_n": np.zeros(0), "normal_force_n": np.zeros(0),
            "press_id": np.zeros(0, np.int64), "contact_mm": np.zeros((0, 3))}


def _sample_arrays(samples: ProbeSamples, method: str) -> dict[str, Any]:
    idx = assign_electrodes(samples.contact_mm)
    target = fit_targets(samples, method="absolute" if method == "minimum" else method,
                         assigned=idx)
    return {"assigned": idx, "assigned_value": samples.electrodes[np.arange(idx.size), idx],
            "target_force_n": target,
            "normal_force_n": np.asarray(samples.normal_force_n, np.float64),
            "press_id": np.asarray(samples.press_id, np.int64),
            "contact_mm": np.asarray(samples.contact_mm, np.float64)}


def fit_electrodes_job(
    recording: Recording,
    rig: Rig | None,
    options: ElectrodeOptions | None = None,
    *,
    alpha: npt.ArrayLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> ElectrodeRun:
    """``biotac-calib fit-electrodes`` as a library call.

    Args:
        recording: The probe session (for ``minimum``: any recording of presses all over the
            surface).
        rig: Its rig; None is allowed for the minimum method only.
        options: Method, sensor, degree, ``min_samples``, force and offset limits (None: the
            defaults).
        alpha: Temperature coefficients of the sensor (None: no temperature stage).
        progress: Called with the name of each step as it starts.

    Raises:
        UsageError: No rig for a method that fits against the ground truth.
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No valid sample, no contact, or a sensor without 19 electrodes.
    """
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.pipeline import replay

    o = options if options is not None else ElectrodeOptions()
    if rig is None and o.method != "minimum":
        raise UsageError(f"the {o.method} method fits the electrodes against the rig's ground "
                         f"truth: pass {param('rig')} (only the minimum method needs none)")
    samples = None
    if rig is not None:
        if progress is not None:
            progress("ground truth and replay")
        samples = probe_samples(recording, rig, sensor_id=o.sensor, alpha=alpha,
                                min_force_n=o.min_force_n, max_offset_mm=o.max_offset_mm)
        res = samples.replay
    else:
        if progress is not None:
            progress("replay")
        res = replay(recording.sensor(o.sensor),
                     alpha=None if alpha is None else np.asarray(alpha, dtype=np.float64))
    assert res is not None
    e_all = np.asarray(res.normalized_electrodes, dtype=np.float64)
    if e_all.shape[1] != N_ELECTRODES:
        raise FitError(f"sensor {o.sensor} has {e_all.shape[1]} electrodes; the electrode "
                       f"calibration is for the {N_ELECTRODES} of the BioTac (table 3.2)")
    if progress is not None:
        progress(f"{o.method} calibration")
    minima_samples = 0
    if o.method == "minimum":
        pressed = e_all[np.asarray(res.contact, dtype=bool)]
        if pressed.shape[0] == 0:
            raise FitError(f"sensor {o.sensor} shows no contact in the recording (normalization "
                           "state idle throughout); press it all over the surface, or choose "
                           f"the probed sensor with {param('sensor')}")
        fit = electrode_minima(pressed, min_samples=o.min_samples, degree=o.degree)
        minima_samples = int(pressed.shape[0])
    else:
        assert samples is not None
        fit = fit_electrodes(samples, method=o.method, degree=o.degree, min_samples=o.min_samples)
    arrays: dict[str, Any] = _empty_samples() if samples is None else _sample_arrays(samples, o.method)
    counts = {} if samples is None else dict(samples.counts)
    presses = 0 if samples is None else int(counts.get("presses", np.unique(
        samples.press_id[samples.press_id >= 0]).size))
    return ElectrodeRun(fit=fit, **arrays, minima_samples=minima_samples, counts=counts,
                        presses=presses, options=o)
