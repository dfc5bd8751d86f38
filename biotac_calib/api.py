"""Every command's library job in one place, for notebooks and the command line.

Each command is ``options -> job -> result -> writer``::

    from biotac_calib import api as jobs
    from biotac_calib.ingest import read_recording

    rec = read_recording(["probe.bag"])
    run = jobs.sweep_job(rec, rig, jobs.SweepOptions(sensor="ff", n_step=0.05))
    jobs.write_sweep_outputs(run, Path("out"))      # sweep.csv, presses.csv, results.npz ...
    again = jobs.SweepRun.load(Path("out"))         # redraws without the recording
"""

from __future__ import annotations

from biotac_calib.calibration import check_calibration_target
from biotac_calib.core.files import StagedOutputs, check_targets
from biotac_calib.fit.temperature_fit import TemperatureFit, TemperatureOptions, fit_temperature_job
from biotac_calib.ingest.tags import CameraTagOptions
from biotac_calib.jobs.evaluate_job import EvaluateRun, evaluate_job, evaluate_samples
from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun, fit_electrodes_job
from biotac_calib.jobs.fit_learned_job import LearnedRun, fit_learned_job
from biotac_calib.jobs.fit_pdc_job import PdcRun, fit_pdc_job
from biotac_calib.jobs.probe_inputs import ProbeInputs, probe_inputs, resolve_rig, rig_for
from biotac_calib.jobs.replay_job import ReplayOptions, ReplayRun, checked_alphas, replay_job
from biotac_calib.jobs.sweep_exponent_job import SweepOptions, SweepRun, sweep_job
from biotac_calib.options import (
    ElectrodeOptions,
    EvaluateOptions,
    LearnedOptions,
    PdcOptions,
)
from biotac_calib.outputs import (
    Written,
    write_replay_outputs,
    write_sweep_outputs,
    write_temperature_outputs,
)
from biotac_calib.outputs.electrodes_outputs import write_electrode_outputs
from biotac_calib.outputs.evaluate_outputs import write_evaluate_outputs
from biotac_calib.outputs.learned_outputs import write_learned_outputs
from biotac_calib.outputs.pdc_outputs import write_pdc_outputs
from biotac_calib.report import ReportOptions, ReportRun, report_job, write_report_outputs

__all__ = [
    "CameraTagOptions",
    "ElectrodeOptions",
    "ElectrodeRun",
    "EvaluateOptions",
    "EvaluateRun",
    "LearnedOptions",
    "LearnedRun",
    "PdcOptions",
    "PdcRun",
    "ProbeInputs",
    "ReplayOptions",
    "ReplayRun",
    "ReportOptions",
    "ReportRun",
    "StagedOutputs",
    "SweepOptions",
    "SweepRun",
    "TemperatureFit",
    "TemperatureOptions",
    "Written",
    "check_calibration_target",
    "check_targets",
    "checked_alphas",
    "evaluate_job",
    "evaluate_samples",
    "fit_electrodes_job",
    "fit_learned_job",
    "fit_pdc_job",
    "fit_temperature_job",
    "probe_inputs",
    "replay_job",
    "report_job",
    "resolve_rig",
    "rig_for",
    "sweep_job",
    "write_electrode_outputs",
    "write_evaluate_outputs",
    "write_learned_outputs",
    "write_pdc_outputs",
    "write_replay_outputs",
    "write_report_outputs",
    "write_sweep_outputs",
    "write_temperature_outputs",
]
