"""The built-in sample calibration: what the tool's own fits make of the built-in samples.

Commands that need a calibration and are given none (``simulate-grasp``) use it and say so.
It is fitted, not written by hand: temperature coefficients of every sensor from the built-in
cold start, and for the probed finger (ff) the contact exponent (sweep-exponent), the pdc
transfer functions (fit-pdc) and the learned estimators (fit-learned) from the built-in probe
session, each with its job's default options. The file is made on first use (~10 s) and cached
beside the sample recordings (``sim.builtin.cache_dir``), with the same atomic write.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

SAMPLE_CALIBRATION = "sample-calibration.yaml"
PROBED_SENSOR = "ff"


def sample_calibration_path() -> Path:
    """Where the sample calibration is cached (it may not exist yet)."""
    from biotac_calib.sim.builtin import sample_paths

    return sample_paths("probe")[0].with_name(SAMPLE_CALIBRATION)


def build_sample_calibration(path: Path, *, progress: Callable[[str], None] | None = None
                             ) -> Path:
    """Fit the sample calibration and write it to ``path``."""
    from biotac_calib.calibration import alpha_for, make_provenance, save_calibration
    from biotac_calib.fit.temperature_fit import TemperatureOptions, fit_temperature_job
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.ingest import read_recording
    from biotac_calib.jobs.fit_learned_job import fit_learned_job
    from biotac_calib.jobs.fit_pdc_job import fit_pdc_job
    from biotac_calib.jobs.sweep_exponent_job import SweepOptions, contact_section, sweep_job
    from biotac_calib.options import LearnedOptions, PdcOptions
    from biotac_calib.outputs import temperature_calibration
    from biotac_calib.outputs.learned_outputs import learned_calibration
    from biotac_calib.outputs.pdc_outputs import pdc_calibration
    from biotac_calib.sim.builtin import sample_paths, sample_recording

    say = progress or (lambda _: None)
    say("fitting temperature on the built-in cold start")
    cold = sample_recording("coldstart")
    cal = temperature_calibration(fit_temperature_job(read_recording([cold]),
                                                      TemperatureOptions()))
    probe = sample_recording("probe")
    rig = load_rig(sample_paths("probe")[1])
    rec = read_recording([probe])
    alpha = alpha_for(cal, PROBED_SENSOR)
    say("sweeping the contact exponent on the built-in probe")
    sweep = sweep_job(rec, rig, SweepOptions(sensor=PROBED_SENSOR), alpha=alpha)
    cal = cal.with_section(PROBED_SENSOR, "contact", contact_section(sweep.result))
    say("fitting the pdc transfer functions")
    cal = pdc_calibration(fit_pdc_job(rec, rig, PdcOptions(sensor=PROBED_SENSOR), alpha=alpha,
                                      contact=cal.section(PROBED_SENSOR, "contact")), cal)
    say("fitting the learned estimators")
    cal = learned_calibration(fit_learned_job(rec, rig, LearnedOptions(sensor=PROBED_SENSOR),
                                              alpha=alpha), cal)
    provenance = make_provenance(
        command_line=["biotac-calib", "(built-in sample calibration)"],
        inputs=[cold, probe, sample_paths("probe")[1]], options={"sensor": PROBED_SENSOR})
    save_calibration(cal, path, provenance=provenance)
    return path


def sample_calibration(*, progress: Callable[[str], None] | None = None) -> Path:
    """The sample calibration's path, fitted on first use."""
    path = sample_calibration_path()
    if path.is_file():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".sample-calibration-", dir=path.parent))
    try:
        os.replace(build_sample_calibration(tmp / path.name, progress=progress), path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
