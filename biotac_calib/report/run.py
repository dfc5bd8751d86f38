"""The whole calibration in one job: every fit of chapter 3 and the grasp of chapter 4.

``report_job`` runs, in order: fit-temperature (cold start), replay, sweep-exponent,
fit-electrodes (the three methods of 3.4.4), fit-pdc, fit-learned, evaluate (held out per
press fold), simulate-grasp with the resulting calibration and, when a grasp recording is
given, replay-grasp. Each step runs when its inputs are there; a step whose inputs are
missing is recorded as skipped with what to record to get it (``ReportRun.skipped``), and a
step whose fit fails on the inputs given is recorded with the fit's own message
(``ReportRun.failed``), so a lab without a probe rig still gets the temperature calibration,
the replay and the thesis' contact exponent. ``ReportRun`` saves every part's arrays under its
step name, so ``render`` redraws the report without the recordings.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from biotac_calib.core.errors import BiotacCalibError, FitError, param
from biotac_calib.core.saved_runs import SavedRun, prefixed, sub_arrays
from biotac_calib.options import ReportOptions, options_from_dict
from biotac_calib.report.calibration_parts import build_calibration
from biotac_calib.report.grasp_check import Plain, grasp_check_parts_from, grasp_check_plain
from biotac_calib.report.report_inputs import (
    RECORD_COLDSTART,
    RECORD_GRASP,
    RECORD_PROBE,
    ReportInputs,
)

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.grasp.closed_loop import GraspSimRun
    from biotac_calib.grasp.grasp_replay import GraspReplayRun
    from biotac_calib.groundtruth import Rig
    from biotac_calib.ingest.recording import Recording
    from biotac_calib.jobs.evaluate_job import EvaluateRun
    from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun
    from biotac_calib.jobs.fit_learned_job import LearnedRun
    from biotac_calib.jobs.fit_pdc_job import PdcRun
    from biotac_calib.jobs.replay_job import ReplayRun
    from biotac_calib.jobs.sweep_exponent_job import SweepRun
    from biotac_calib.sim.sensor_model import SensorModel

STEPS = ("temperature", "replay", "sweep", "electrodes", "pdc", "learned", "evaluate",
         "sensor_model", "simulate_grasp", "replay_grasp")
"""The report's steps, in the order they run."""

STEP_TITLES = {
    "temperature": "fit-temperature (cold start)",
    "replay": "replay (preprocessing)",
    "sweep": "sweep-exponent",
    "electrodes": "fit-electrodes (3 methods)",
    "pdc": "fit-pdc",
    "learned": "fit-learned",
    "evaluate": "evaluate (held out)",
    "sensor_model": "fit-sensor-model (half the presses)",
    "simulate_grasp": "simulate-grasp",
    "replay_grasp": "replay-grasp",
}

THESIS_CONTACT = {"method": "improved", "exponent": 1.1}
"""The contact section used without a probe session: eq. 3.11 at the thesis' best exponent
(thesis fig. 3.18: n = 1.1, 2.01 mm mean error over 87,000 contacts)."""

ELECTRODE_METHODS = ("absolute", "partial", "minimum")



class ReportProgress(Protocol):
    """What ``report_job`` tells while it works; the command line draws it."""

    def start(self, step: str) -> None:
        """``step`` begins."""

    def done(self, step: str, count: str, seconds: float) -> None:
        """``step`` ended after ``seconds``; ``count`` is its own figure of work (``16,078
        samples fitted``)."""

    def skip(self, step: str, reason: str) -> None:
        """``step`` does not run for these inputs."""




@dataclass(frozen=True)
class StepLog:
    """One step of a run as ``run.log`` and the progress table show it."""

    step: str
    status: str  # "done", "skipped" or "failed"
    count: str = ""
    reason: str = ""
    seconds: float = field(default=0.0, metadata={"saved": False})  # same input, same files


_PART = {"saved": "hook"}
"""A field ``ReportRun`` saves itself: a step's result, with its kind and options, under its
part name."""


@dataclass(frozen=True)
class ReportRun(SavedRun):
    """Every part ``report_job`` computed (None where the step did not run).

    Attributes:
        temperature, replay, sweep, electrodes, pdc, learned, evaluate, grasp_sims,
        grasp_replay: The steps' own results (``electrodes`` by method, ``grasp_sims`` one
            per seed).
        contact: The calibration's contact section (the sweep's, or ``THESIS_CONTACT``).
        skipped: Per step not run, what to record to get it.
        failed: Per step whose fit refused the inputs, its message.
        log: The steps as they ran (times are not saved: same input, same files).
        inputs: Per input role (coldstart, probe, rig, grasp), the file names.
        grasp_check: What the simulated grasps ran on: ``sensor_model`` (its description;
            absent: the built-in hand), the presses of the calibration under test and of the
            model (disjoint), and the calibration under test's sections.
        sensor_model: The sensor model's file content (``sim.sensor_model``; empty: none).
        builtin: The inputs were the built-in samples.
        options: The run's options.
    """

    KIND: ClassVar[str] = "report"

    # the steps' results: saved by ``to_arrays`` below, each under its part name (``parts``)
    temperature: TemperatureFit | None = field(default=None, metadata=_PART)
    replay: ReplayRun | None = field(default=None, metadata=_PART)
    sweep: SweepRun | None = field(default=None, metadata=_PART)
    electrodes: dict[str, ElectrodeRun] = field(default_factory=dict, metadata=_PART)
    pdc: PdcRun | None = field(default=None, metadata=_PART)
    learned: LearnedRun | None = field(default=None, metadata=_PART)
    evaluate: EvaluateRun | None = field(default=None, metadata=_PART)
    grasp_sims: list[GraspSimRun] = field(default_factory=list, metadata=_PART)
    grasp_replay: GraspReplayRun | None = field(default=None, metadata=_PART)
    contact: dict[str, Any] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    log: list[StepLog] = field(default_factory=list)
    inputs: dict[str, list[str]] = field(default_factory=dict)
    grasp_check: dict[str, Any] = field(default_factory=dict)
    sensor_model: dict[str, Any] = field(default_factory=dict)
    builtin: bool = False
    options: ReportOptions = field(default_factory=ReportOptions)

    def parts(self) -> dict[str, SavedRun]:
        """The saved sub-runs by their name in ``results.npz``."""
        single = ("temperature", "replay", "sweep", "pdc", "learned", "evaluate")
        out: dict[str, SavedRun] = {n: getattr(self, n) for n in single
                                    if getattr(self, n) is not None}
        out.update({f"electrodes_{method}": run for method, run in self.electrodes.items()})
        out.update({f"grasp_sim_{i}": sim for i, sim in enumerate(self.grasp_sims)})
        if self.grasp_replay is not None:
            out["grasp_replay"] = self.grasp_replay
        return out

    def summary_lines(self) -> list[str]:
        """Per verdict: part, deciding figure and value, target, verdict (``report``'s table)."""
        from biotac_calib.report.verdicts import verdicts

        return [f"{v.title}: {v.figure} = {'-' if v.value is None else f'{v.value:.3f} {v.unit}'.strip()}"
                f" (target {v.target}): {v.status}" for v in verdicts(self)]

    def json_summary(self, *, provenance: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """``metrics.json`` (``metrics_document``; ``provenance`` names the inputs)."""
        from biotac_calib.report.verdicts import metrics_document

        return metrics_document(self, provenance or {})

    def notes(self) -> list[str]:
        """Each step whose fit refused the inputs, with its message."""
        return [f"{STEP_TITLES[s]} refused the inputs: {text}" for s, text in self.failed.items()]

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """The sections of the run's calibration (``calibration``), by sensor."""
        return {sid: dict(secs) for sid, secs in self.calibration().sensors.items()}

    def calibration(self) -> Calibration:
        """The calibration the run makes: temperature of every sensor of the cold start, and
        for the probed sensor contact, pdc and learned sections where they were fitted."""
        return build_calibration(self.options.probed, temperature=self.temperature,
                                 contact=self.contact, pdc=self.pdc, learned=self.learned)

    def to_arrays(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """The generic fields; each part's arrays under ``<name>/``, its kind, meta, options in
        ``meta["parts"][<name>]``."""
        arrays, meta = super().to_arrays()
        parts_meta: dict[str, Any] = {}
        for name, part in self.parts().items():
            a, m = part.to_arrays()
            arrays.update(prefixed(a, name))
            parts_meta[name] = {"kind": part.KIND, "meta": m, "options": part.options_data()}
        meta.update(parts=parts_meta, electrode_methods=list(self.electrodes),
                    grasp_sims=len(self.grasp_sims))
        return arrays, meta

    def options_data(self) -> dict[str, Any]:
        return self.options.resolved()

    @classmethod
    def options_from(cls, options: Mapping[str, Any]) -> ReportOptions:
        # options.yaml holds the resolved options of every step too: the report's own here
        own = {k: v for k, v in options.items() if k in ReportOptions.__dataclass_fields__}
        return options_from_dict(ReportOptions, own)

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any],
                    options: Mapping[str, Any]) -> ReportRun:
        classes = _part_classes()
        parts: dict[str, Any] = {
            name: classes[pm["kind"]].from_arrays(sub_arrays(arrays, name), pm["meta"],
                                                  pm["options"])
            for name, pm in meta["parts"].items()}
        return dataclasses.replace(
            super().from_arrays(arrays, meta, options), temperature=parts.get("temperature"),
            replay=parts.get("replay"), sweep=parts.get("sweep"), pdc=parts.get("pdc"),
            learned=parts.get("learned"), evaluate=parts.get("evaluate"),
            electrodes={m: parts[f"electrodes_{m}"] for m in meta["electrode_methods"]},
            grasp_sims=[parts[f"grasp_sim_{i}"] for i in range(int(meta["grasp_sims"]))],
            grasp_replay=parts.get("grasp_replay"))


def _part_classes() -> dict[str, type[SavedRun]]:
    from biotac_calib.fit.temperature_fit import TemperatureFit
    from biotac_calib.grasp.closed_loop import GraspSimRun
    from biotac_calib.grasp.grasp_replay import GraspReplayRun
    from biotac_calib.jobs.evaluate_job import EvaluateRun
    from biotac_calib.jobs.fit_electrodes_job import ElectrodeRun
    from biotac_calib.jobs.fit_learned_job import LearnedRun
    from biotac_calib.jobs.fit_pdc_job import PdcRun
    from biotac_calib.jobs.replay_job import ReplayRun
    from biotac_calib.jobs.sweep_exponent_job import SweepRun

    classes: Sequence[type[SavedRun]] = (TemperatureFit, ReplayRun, SweepRun, ElectrodeRun,
                                         PdcRun, LearnedRun, EvaluateRun, GraspSimRun,
                                         GraspReplayRun)
    return {c.KIND: c for c in classes}


def thesis_contact_section() -> dict[str, Any]:
    """``THESIS_CONTACT`` as a calibration section (the skin radius of the lab's code)."""
    from biotac_calib.core.geometry import SKIN_RADIUS_MM

    return {**THESIS_CONTACT, "radius_mm": float(SKIN_RADIUS_MM),
            "source": "thesis fig. 3.18 (no probe session fitted)"}


@dataclass(frozen=True)
class Task:
    """A step that can run in a worker process: its work and its count line."""

    step: str
    work: Callable[[], Any]
    count: Callable[[Any], str]


_FORKED_TASKS: list[Task] = []


def _to_plain(result: Any) -> Any:
    """A result as arrays and plain data (what crosses from a worker, as ``save`` writes it)."""
    if isinstance(result, SavedRun):
        arrays, meta = result.to_arrays()
        return ("run", result.KIND, arrays, meta, result.options_data())
    if isinstance(result, Plain):
        return ("plain", result.data)
    if isinstance(result, dict):
        return ("dict", {k: _to_plain(v) for k, v in result.items()})
    raise TypeError(f"cannot send a {type(result).__name__} from a worker")


def _from_plain(data: Any) -> Any:
    if data[0] == "plain":
        return Plain(data[1])
    if data[0] == "run":
        _, kind, arrays, meta, options = data
        return _part_classes()[kind].from_arrays(arrays, meta, options)
    return {k: _from_plain(v) for k, v in data[1].items()}


def _run_forked(i: int) -> tuple[str, Any, float]:
    """Task ``i`` in a forked worker: ("done", plain result) or ("failed", message)."""
    from biotac_calib.core.errors import BiotacCalibError

    t0 = time.perf_counter()
    try:
        result = _FORKED_TASKS[i].work()
    except FitError as exc:
        return "failed", str(exc), time.perf_counter() - t0
    except BiotacCalibError as exc:
        return "error", str(exc), time.perf_counter() - t0
    return "done", _to_plain(result), time.perf_counter() - t0


class _Runner:
    """Runs the steps, keeps their log and tells the progress."""

    def __init__(self, progress: ReportProgress | None) -> None:
        self.progress = progress
        self.log: list[StepLog] = []
        self.skipped: dict[str, str] = {}
        self.failed: dict[str, str] = {}

    def skip(self, step: str, reason: str) -> None:
        self.skipped[step] = reason
        self.log.append(StepLog(step, "skipped", reason=reason))
        if self.progress is not None:
            self.progress.skip(step, reason)

    def _failed(self, step: str, message: str, seconds: float) -> None:
        self.failed[step] = message
        self.log.append(StepLog(step, "failed", reason=message, seconds=seconds))
        if self.progress is not None:
            self.progress.skip(step, f"failed: {message}")

    def _done(self, step: str, result: Any, count: Callable[[Any], str], seconds: float
              ) -> Any:
        text = count(result)
        self.log.append(StepLog(step, "done", count=text, seconds=seconds))
        if self.progress is not None:
            self.progress.done(step, text, seconds)
        return result

    def run(self, step: str, work: Callable[[], Any], count: Callable[[Any], str], *,
            refusals: tuple[type[Exception], ...] = (FitError,)) -> Any:
        """``work()``, or None when it refuses the inputs (one of ``refusals``; the message
        is kept)."""
        if self.progress is not None:
            self.progress.start(step)
        t0 = time.perf_counter()
        try:
            result = work()
        except refusals as exc:
            self._failed(step, str(exc), time.perf_counter() - t0)
            return None
        return self._done(step, result, count, time.perf_counter() - t0)

    def run_many(self, tasks: Sequence[Task], *, jobs: int) -> dict[str, Any]:
        """Every task's result (None where its fit refused the inputs), in worker processes
        when ``jobs`` > 1; the same results either way, logged in task order."""
        if jobs <= 1 or len(tasks) < 2:
            return {t.step: self.run(t.step, t.work, t.count) for t in tasks}
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from biotac_calib.core.errors import RecordingError

        for t in tasks:
            if self.progress is not None:
                self.progress.start(t.step)
        _FORKED_TASKS[:] = tasks
        try:
            # fork: the workers share the recordings already read, nothing is pickled in
            with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)),
                                     mp_context=multiprocessing.get_context("fork")) as pool:
                futures = [pool.submit(_run_forked, i) for i in range(len(tasks))]
                outcomes = [f.result() for f in futures]
        finally:
            _FORKED_TASKS.clear()
        out: dict[str, Any] = {}
        for t, (status, value, seconds) in zip(tasks, outcomes, strict=True):
            if status == "error":
                raise RecordingError(value)
            if status == "failed":
                self._failed(t.step, value, seconds)
                out[t.step] = None
            else:
                out[t.step] = self._done(t.step, _from_plain(value), t.count, seconds)
        return out


def _messages(rec: Recording) -> str:
    return f"{rec.counts.used:,} messages"


def report_job(
    inputs: ReportInputs,
    options: ReportOptions = ReportOptions(),
    *,
    jobs: int = 1,
    progress: ReportProgress | None = None,
) -> ReportRun:
    """The whole calibration of ``inputs``: every step their recordings allow.

    Args:
        inputs: The recordings (each optional) and the rig.
        options: Sensor, limits, folds and seeds of every step.
        jobs: Worker processes for the independent fits (the results do not depend on it).
        progress: Told when each step starts, ends (with its count) or is skipped.

    Raises:
        UsageError: No recording at all, or a sensor the recordings do not have.
        RecordingError, RigError: From the ground truth of the probe session.
    """
    from biotac_calib.report.report_inputs import resolve_report_options

    options, _ = resolve_report_options(inputs, options)
    sensor = options.probed
    steps = _Runner(progress)
    main = inputs.probe if inputs.probe is not None else inputs.coldstart

    temperature = _temperature(inputs, options, steps)
    alphas = ({sid: f.alpha for sid, f in temperature.sensors.items()}
              if temperature is not None else {})
    alpha = alphas.get(sensor)
    replay = None
    if main is None:
        steps.skip("replay", f"no cold start or probe session: {RECORD_PROBE}")
    else:
        from biotac_calib.jobs.replay_job import replay_job

        replay = steps.run("replay", lambda: replay_job(main, options.replay(), alphas=alphas),
                           lambda r: f"{sum(len(x.t_ns) for x in r.results.values()):,} "
                                     "samples replayed")
    no_truth = inputs.ground_truth()
    sweep = pdc = learned = evaluate = None
    split: tuple[Calibration, SensorModel, dict[str, Any]] | None = None
    electrodes: dict[str, ElectrodeRun] = {}
    contact: dict[str, Any] = {}
    if no_truth is not None:
        for step in ("sweep", "pdc", "learned", "evaluate"):
            steps.skip(step, no_truth)
        contact = thesis_contact_section() if main is not None else {}
        if main is not None:
            electrodes = _electrodes(main, None, options, alpha, steps, methods=("minimum",),
                                     why=no_truth)
        else:
            steps.skip("electrodes", no_truth)
    else:
        assert inputs.probe is not None and inputs.rig is not None
        probe, rig = inputs.probe, inputs.rig
        from biotac_calib.jobs.sweep_exponent_job import contact_section, sweep_job

        sweep = steps.run("sweep", lambda: sweep_job(probe, rig, options.sweep(), alpha=alpha),
                          lambda r: f"{r.result.samples:,} samples in {r.result.presses} presses")
        contact = contact_section(sweep.result) if sweep is not None else thesis_contact_section()
        from biotac_calib.jobs.evaluate_job import evaluate_job
        from biotac_calib.jobs.fit_learned_job import fit_learned_job
        from biotac_calib.jobs.fit_pdc_job import fit_pdc_job

        # held out per press fold, evaluate refits every model and takes only the
        # temperature from the calibration: it runs beside the fits, not after them
        held_cal = build_calibration(sensor, temperature=temperature, contact={}, pdc=None,
                                     learned=None)
        found = steps.run_many([
            Task("electrodes", lambda: _fit_electrodes(probe, rig, options, alpha,
                                                       ELECTRODE_METHODS),
                 lambda r: ", ".join(r) + " fitted"),
            Task("pdc", lambda: fit_pdc_job(probe, rig, options.pdc(), alpha=alpha,
                                            contact=contact),
                 lambda r: f"{int(r.force_n.size):,} samples fitted"),
            Task("learned", lambda: fit_learned_job(probe, rig, options.learned(), alpha=alpha),
                 lambda r: f"{options.folds} folds"),
            Task("evaluate", lambda: evaluate_job(probe, rig, held_cal, options.evaluate()),
                 lambda r: f"{r.metrics['samples']:,} samples, {options.folds} press folds"),
            # the grasp check's own fits (disjoint halves): beside the others, not after them
            Task("sensor_model", lambda: grasp_check_plain(probe, rig, sensor, alpha,
                                                           temperature, options),
                 lambda r: f"model on {r.data['check']['model_presses']} presses, calibration "
                           f"under test on {r.data['check']['calibration_presses']}"),
        ], jobs=jobs)
        electrodes = found["electrodes"] or {}
        pdc, learned, evaluate = found["pdc"], found["learned"], found["evaluate"]
        split = grasp_check_parts_from(found["sensor_model"])
    cal = build_calibration(sensor, temperature=temperature, contact=contact, pdc=pdc,
                            learned=learned)
    check: dict[str, Any] = {}
    model = None
    grasp_cal = cal
    if no_truth is None:
        if split is not None:
            grasp_cal, model, check = split
    else:
        steps.skip("sensor_model", no_truth)
    grasp_sims = _simulate(grasp_cal, options, steps, model)
    grasp_replay = None
    if inputs.grasp is None:
        steps.skip("replay_grasp", f"no grasp recording: {RECORD_GRASP}")
    elif options.fingers is None:
        steps.skip("replay_grasp", f"the grasp recording has the BioTacs "
                   f"{', '.join(inputs.grasp.sensors)}: name its first finger and thumb with "
                   f"{param('fingers')}")
    else:
        from biotac_calib.grasp.grasp_replay import replay_grasp_job

        grasp = inputs.grasp
        grasp_replay = steps.run(
            "replay_grasp", lambda: replay_grasp_job(grasp, cal, options.replay_grasp(),
                                                     truth=inputs.grasp_truth),
            lambda r: f"{_messages(grasp)} replayed", refusals=(BiotacCalibError,))
    return ReportRun(temperature=temperature, replay=replay, sweep=sweep,
                     electrodes=electrodes, pdc=pdc, learned=learned, evaluate=evaluate,
                     grasp_sims=grasp_sims, grasp_replay=grasp_replay, contact=contact,
                     grasp_check=check, sensor_model={} if model is None else model.to_dict(),
                     skipped=steps.skipped, failed=steps.failed, log=steps.log,
                     inputs=_input_names(inputs), builtin=inputs.builtin, options=options)


def _input_names(inputs: ReportInputs) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for role in ("coldstart", "probe", "grasp"):
        rec = getattr(inputs, role)
        if rec is not None:
            out[role] = [s.path.name for s in rec.sources]
    return out


def _temperature(inputs: ReportInputs, options: ReportOptions, steps: _Runner
                 ) -> TemperatureFit | None:
    if inputs.coldstart is None:
        steps.skip("temperature", f"no cold start: {RECORD_COLDSTART}")
        return None
    from biotac_calib.fit.temperature_fit import fit_temperature_job

    cold = inputs.coldstart
    fit: TemperatureFit | None = steps.run(
        "temperature", lambda: fit_temperature_job(cold, options.temperature()),
        lambda r: f"{sum(f.n_idle for f in r.sensors.values()):,} idle samples fitted")
    return fit


def _fit_electrodes(recording: Recording, rig: Rig | None, options: ReportOptions,
                    alpha: Any, methods: Sequence[str]) -> dict[str, ElectrodeRun]:
    """The electrode methods that fit these inputs; FitError when none does."""
    from biotac_calib.jobs.fit_electrodes_job import fit_electrodes_job

    runs: dict[str, ElectrodeRun] = {}
    refused: list[str] = []
    for method in methods:
        try:
            runs[method] = fit_electrodes_job(recording, rig, options.electrodes(method),
                                              alpha=alpha)
        except FitError as exc:
            refused.append(f"{method}: {exc}")
    if not runs:
        raise FitError("; ".join(refused))
    return runs


def _electrodes(recording: Recording, rig: Rig | None, options: ReportOptions,
                alpha: Any, steps: _Runner, *, methods: Sequence[str],
                why: str = "") -> dict[str, ElectrodeRun]:
    runs: dict[str, ElectrodeRun] | None = steps.run(
        "electrodes", lambda: _fit_electrodes(recording, rig, options, alpha, methods),
        lambda r: ", ".join(r) + (" fitted" if not why else
                                  " fitted (the other methods need ground truth)"))
    return runs or {}


def _simulate(cal: Calibration, options: ReportOptions, steps: _Runner,
              model: SensorModel | None = None) -> list[GraspSimRun]:
    from biotac_calib.grasp.closed_loop import simulate_grasp_job

    sims: list[GraspSimRun] = []
    fingers = options.simulated_fingers
    # in newtons when the first finger has a force calibration, else on a pdc target
    force = (cal.section(fingers[0], "contact") is not None
             and cal.section(fingers[0], "pdc") is not None)
    if not any(f in cal.sensors for f in fingers):
        steps.skip("simulate_grasp", f"no calibration of the grasping fingers "
                   f"({', '.join(fingers)}): {RECORD_COLDSTART}")
        return sims

    def work() -> list[GraspSimRun]:
        for k in range(options.grasp_seeds):
            sims.append(simulate_grasp_job(cal, options.simulate_grasp(k, force_mode=force),
                                           sensor_model=model))
        return sims

    out: list[GraspSimRun] | None = steps.run(
        "simulate_grasp", work,
        lambda r: f"{sum(s.options.duration_s for s in r):.1f} s simulated, {len(r)} seeds",
        refusals=(BiotacCalibError,))
    return out or []
