"""``biotac-calib fit-sensor-model``: a model of the probed sensor for the simulated grasp.

``fit_sensor_model_job(recording, rig, options)`` takes the probe samples
(``fit.probe_samples``) and fits ``fit.sensor_model_fit``; the result's writer
(``outputs.sensor_model_outputs``) writes the model file that ``simulate-grasp --sensor-model``
and ``report`` read.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.geometry import N_ELECTRODES
from biotac_calib.options import SensorModelOptions

if TYPE_CHECKING:
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording, TagPoses
    from biotac_calib.sim.sensor_model import SensorModel


def fidelity_lines(model: SensorModel) -> list[str]:
    """The held-out fidelity in two lines (electrodes, pdc), each next to the sensor's noise
    and to a constant response."""
    f = model.fidelity
    if not f:
        return []
    return [f"held-out fidelity ({f['folds']} press folds, {f['samples']:,} samples in "
            f"contact): electrodes median RMSE {f['electrodes_median_rmse']:.1f} counts "
            f"(constant response {f['electrodes_median_constant_rmse']:.1f}, noise "
            f"{f['electrodes_median_noise']:.2f})",
            f"pdc RMSE {f['pdc_rmse']:.1f} counts (constant response "
            f"{f['pdc_constant_rmse']:.1f}, noise {f['pdc_noise']:.2f})"]


@dataclass(frozen=True)
class SensorModelRun:
    """What ``fit_sensor_model_job`` made: the model and the options.

    Attributes:
        model: The sensor model.
        options: The options.
        extra_notes: What the fit assumed.
    """

    model: SensorModel
    options: SensorModelOptions = field(default_factory=SensorModelOptions)
    extra_notes: list[str] = field(default_factory=list)

    def notes(self) -> list[str]:
        """What to tell the user before the outputs are written."""
        out = list(self.extra_notes)
        src = self.model.source
        left = src.get("left_out_touching", 0) + src.get("left_out_no_point", 0)
        if left:
            out.append(f"{left} presses left out of the sensor model ("
                       f"{src.get('left_out_touching', 0)} touching at their start, "
                       f"{src.get('left_out_no_point', 0)} without a contact point)")
        return out

    def summary_lines(self) -> list[str]:
        """What the command prints without ``--json``."""
        m = self.model
        return [f"sensor model of {m.sensor}: {m.source.get('presses')} presses, forces up to "
                f"{m.max_force_n:.2f} N",
                f"dynamics: electrode lags {1000 * m.electrode_fast_s:.0f} ms and "
                f"{1000 * m.electrode_slow_s:.0f} ms (creep {m.creep_fraction:.2f}), pdc lag "
                f"{1000 * m.pdc_lag_s:.0f} ms; press-to-press spread {100 * m.gain_spread[0]:.1f} % "
                f"(electrodes), {100 * m.gain_spread[1]:.1f} % (pdc)",
                *fidelity_lines(m)]

    def json_summary(self, outputs: Sequence[Path] = ()) -> dict[str, Any]:
        """The ``--json`` object."""
        m = self.model
        return {"sensor": m.sensor, "presses": m.source.get("presses"),
                "max_force_n": m.max_force_n,
                "dynamics": {"electrode_fast_s": m.electrode_fast_s,
                             "electrode_slow_s": m.electrode_slow_s,
                             "creep_fraction": m.creep_fraction, "pdc_lag_s": m.pdc_lag_s},
                "gain_spread": {"electrodes": m.gain_spread[0], "pdc": m.gain_spread[1]},
                "noise": {"electrodes_median": float(np.median(m.noise[:N_ELECTRODES])),
                          "pdc": float(m.noise[N_ELECTRODES])},
                "fidelity": m.fidelity, "outputs": [str(p) for p in outputs]}


def fit_sensor_model_job(
    recording: Recording,
    rig: Rig,
    options: SensorModelOptions | None = None,
    *,
    alpha: npt.ArrayLike | None = None,
    tags: dict[int, TagPoses] | None = None,
    presses: npt.ArrayLike | None = None,
    progress: Callable[[str], None] | None = None,
) -> SensorModelRun:
    """``biotac-calib fit-sensor-model`` as a library call.

    Args:
        recording: The probe session.
        rig: Its rig.
        options: Sensor, ground-truth limits, kernel width, folds.
        alpha: Temperature coefficients of the sensor (None: no temperature stage; the model
            reads raw counts, so alpha only steers the replay's contact check).
        tags: Tag poses to use instead of the recording's.
        presses: Press indices to fit on (None: all).
        progress: Called with the name of each step as it starts.

    Raises:
        RigError, TopicError, RecordingError: From the ground truth.
        FitError: No press to fit, too few idle samples, a sensor without 19 electrodes.
    """
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.fit.sensor_model_fit import fit_sensor_model

    options = options or SensorModelOptions()
    if progress is not None:
        progress("ground truth")
    samples = probe_samples(recording, rig, sensor_id=options.sensor, alpha=alpha, tags=tags,
                            min_force_n=options.min_force_n, max_offset_mm=options.max_offset_mm)
    if progress is not None:
        progress("sensor model")
    names = sorted(s.path.name for s in recording.sources)
    model = fit_sensor_model(samples, presses=presses, kernel_mm=options.kernel_mm,
                             folds=options.folds, seed=options.seed,
                             source={"recording": ", ".join(names)})
    return SensorModelRun(model=model, options=options)
