"""``biotac-calib simulate-grasp``: verify a calibration in closed loop, the way chapter 4 uses it.

The plant (``grasp.plant``) runs at the 1 kHz control cycle. Every 10 ms each fingertip's
BioTac is simulated from the force and contact point the plant gives it
(``sim.sensor_stream``, the forward model of ``docs/model.md``), and its sample goes through the
preprocessing pipeline with the calibration, exactly as ``replay`` runs it
(``pipeline.stream``), then through contact() (``pipeline.contact``) and the calibration's
force estimator (``estimators``). The controller (``grasp.controller``, algorithm 1) decides
from those alone; the simulation's truth (true forces, object position) is only scored.

The verdict (``calibration_ok``): the true held grip force settles within ``tolerance_rel`` of
the target and the object moves less than ``max_displacement_mm`` (and a fragile object does
not break). In pdc mode (the thesis' ``--target-pdc``) the held force has no target in newtons:
only the settling of the pdc grip and the displacement are judged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.saved_runs import SavedRun
from biotac_calib.grasp.controller import PHASES, TactileController, gains_for_unit
from biotac_calib.grasp.plant import OBJECTS, Plant
from biotac_calib.options import SimulateGraspOptions
from biotac_calib.pipeline.contact_detector import contact_config_for_noise, idle_noise_counts

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.sim.sensor_model import SensorModel

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

FINGERS = ("ff", "th")
"""The grasping fingers, in the plant's joint order (ffj3, thj5)."""
CONTROL_HZ = 1000
TACTILE_EVERY = 10
"""Control cycles per tactile sample (100 Hz)."""
TOUCH_N = 0.05
"""True touch: the force above which the skin touches (the forward model's threshold)."""
ON_BEFORE_WARM_S = 3600.0
"""Seconds the sensors have been on without ``cold_start`` (warm: no drift left to speak of)."""
OPEN_NOISE_SKIP = 5
"""Tactile samples at the start left out of the open phase's noise (the first offset)."""
OPEN_NOISE_MIN = 30
"""Fewest open-phase samples for the noise that sets contact()'s thresholds."""
STEADY_WINDOW_S = 1.0
"""The steady state is the mean over the last second."""
HOLD_BAND_REL = 0.05
"""The holding phase starts where the controller's estimate enters this band for good."""
NEAR_PAD_PRESSES = 12
"""With a sensor model, a grasp touches at one of this many probe presses nearest the pad
centre."""


@dataclass(frozen=True)
class GraspSetup:
    """The grasp's random part, drawn from the seed: where each fingertip touches the skin and
    the press-to-press gains of that touch (as the forward model varies them per press)."""

    contact_mm: FloatArray       # 2 x 3, BioTac frame, on the skin
    press_gain: FloatArray       # 2
    pdc_press_gain: FloatArray   # 2

    @classmethod
    def draw(cls, seed: int, model: SensorModel | None = None) -> GraspSetup:
        """The built-in hand's touch: around the pad centre (E17), as a pinch touches, with
        the forward model's press-to-press gains. With a sensor model: one of the probe's
        press points among the ``NEAR_PAD_PRESSES`` nearest the pad centre (the model has
        data there), with the model's press-to-press spread."""
        from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, project_to_surface

        rng = np.random.default_rng([seed, 0x6A5])
        pad = ELECTRODE_SURFACE_MM[16]
        if model is None:
            point = project_to_surface(pad[None, :] + 1.5 * rng.standard_normal((2, 3)))
            spread = (0.15, 0.05)
        else:
            near = np.argsort(np.linalg.norm(model.press_points_mm - pad, axis=1),
                              kind="stable")[:NEAR_PAD_PRESSES]
            point = model.press_points_mm[rng.choice(near, size=2)]
            spread = model.gain_spread
        return cls(contact_mm=point, press_gain=np.exp(spread[0] * rng.standard_normal(2)),
                   pdc_press_gain=np.exp(spread[1] * rng.standard_normal(2)))


@dataclass(frozen=True)
class GraspSimRun(SavedRun):
    """What ``simulate_grasp_job`` did: 1 kHz plant traces, 100 Hz tactile traces, phases, the
    figures and the verdict.

    Attributes:
        t_s: Control cycle times (s), n.
        q_rad: Joint angles (ffj3, thj5), n x 2.
        effort_nm: Commanded efforts, n x 2.
        true_force_n: Fingertip normal forces, n x 2.
        object_mm: Object position along the grasp line (mm, 0 at the start), n.
        tactile_t_s: Tactile sample times (s), m.
        pdc: Normalized pdc per finger, m x 2 (counts).
        force_estimate_n: The calibration's force estimate per finger, m x 2 (NaN: none).
        contact: contact() per finger, m x 2.
        state_contact: The normalization state machine's contact state, m x 2.
        phases: ``[{"name", "start_s"}]`` in order (start None: not reached).
        metrics: The ``--json`` figures.
        reasons: Why the verdict is false (empty when true).
        notes: What the run assumed (estimators missing, sample calibration ...).
        options: The options.
    """

    KIND: ClassVar[str] = "simulate-grasp"

    t_s: FloatArray
    q_rad: FloatArray
    effort_nm: FloatArray
    true_force_n: FloatArray
    object_mm: FloatArray
    tactile_t_s: FloatArray
    pdc: FloatArray
    force_estimate_n: FloatArray
    contact: BoolArray
    state_contact: BoolArray
    phases: list[dict[str, Any]]
    metrics: dict[str, Any]
    reasons: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    options: SimulateGraspOptions = field(default_factory=SimulateGraspOptions)

    @property
    def calibration_ok(self) -> bool:
        return bool(self.metrics["calibration_ok"])

    def json_summary(self) -> dict[str, Any]:
        """The ``--json`` object."""
        return dict(self.metrics)

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """None: the simulated grasp verifies a calibration and writes none."""
        return {}

    def summary_lines(self) -> list[str]:
        """What the command prints without ``--json``."""
        m = self.metrics
        target = (f"{m['target_force_n']:g} N" if m["target_force_n"] is not None
                  else f"pdc {m['target_pdc']:g}")
        lat = ", ".join(f"{f} {v:g} ms" if v is not None else f"{f} -"
                        for f, v in m["contact_latency_ms"].items())
        lines = [f"grasp: {m['object']} object, target {target}, seed {m['seed']}"
                 + (", cold start" if m["cold_start"] else ""),
                 f"sensor: {m.get('sensor', 'built-in hand')}",
                 "phases: " + ", ".join(f"{p['name']} {p['start_s']:.2f} s" if p["start_s"]
                                        is not None else f"{p['name']} -" for p in self.phases),
                 f"held force (true, last 1 s): {m['steady_state_force_n']:.3f} N"
                 + (f" ({100 * m['steady_state_error_rel']:.1f} % off)"
                    if m["steady_state_error_rel"] is not None else ""),
                 "settling time: " + (f"{m['settling_time_s']:.2f} s" if m["settling_time_s"]
                                      is not None else "not settled"),
                 f"object displacement: {m['object_displacement_mm']:.2f} mm",
                 f"contact latency: {lat}",
                 "calibration ok" if m["calibration_ok"] else "calibration NOT ok"]
        return lines


@dataclass
class _Finger:
    """One fingertip's sensing chain: forward model -> pipeline -> contact() -> estimator."""

    stepper: Any
    pipeline: Any
    detector: Any
    estimator: Any | None


def _fingers(calibration: Calibration, options: SimulateGraspOptions,
             model: SensorModel | None = None) -> tuple[list[_Finger], list[str]]:
    from biotac_calib.calibration import temperature_alphas
    from biotac_calib.core.geometry import N_ELECTRODES
    from biotac_calib.estimators import ForceEstimator
    from biotac_calib.pipeline.contact_detector import ContactDetector
    from biotac_calib.pipeline.streaming import StreamingPipeline, sample_steps_from_sections
    from biotac_calib.sim.model import sample_hand
    from biotac_calib.sim.sensor_model import SensorModelStepper
    from biotac_calib.sim.sensor_stream import SensorStepper

    hand = sample_hand(options.hand_seed) if model is None else {}
    out = []
    t0 = 0.0 if options.cold_start else ON_BEFORE_WARM_S
    needs = ("contact", "pdc") if options.estimator == "idw" else ("learned",)
    alphas, notes = temperature_alphas(calibration, dict.fromkeys(options.fingers, N_ELECTRODES),
                                       source="the calibration",
                                       subject="the simulated grasp uses")
    if model is not None:
        if options.cold_start:
            from biotac_calib.core.errors import OptionError

            raise OptionError("cold_start", "needs the built-in hand: a sensor model holds the "
                                            "probe session's temperature (no warm-up)")
        others = [c for c in options.fingers if c != model.sensor]
        if others:
            notes.append(f"{' and '.join(others)} {'was' if len(others) == 1 else 'were'} not "
                         f"probed: {'it responds' if len(others) == 1 else 'they respond'} as "
                         f"the probed {model.sensor} ({model.describe()})")
    else:
        notes.append(f"the grasp ran on the built-in simulated hand (hand seed "
                     f"{options.hand_seed}), not on the sensor the calibration was made for: "
                     "give a sensor model (fit-sensor-model) to verify on that sensor")
    for i, (sid, cal_id) in enumerate(zip(FINGERS, options.fingers, strict=True)):
        sections = calibration.sensors.get(cal_id, {})
        alpha = alphas[cal_id]
        estimator = None
        if options.force_mode:
            missing = [s for s in needs if sections.get(s) is None]
            if missing:
                notes.append(f"{cal_id}: no {' or '.join(missing)} section, so no force "
                             "estimate (the grip is estimated from the other finger)")
            else:
                estimator = ForceEstimator.from_calibration(
                    sections, kind="learned" if options.estimator == "learned" else "idw")
        stepper: Any = (
            SensorStepper(hand[sid], seed=[options.seed, i, 0xB10], t0_s=t0,
                          dt_s=TACTILE_EVERY / CONTROL_HZ) if model is None else
            SensorModelStepper(model, seed=[options.seed, i, 0xB10],
                               dt_s=TACTILE_EVERY / CONTROL_HZ))
        out.append(_Finger(
            stepper=stepper,
            pipeline=StreamingPipeline(alpha=alpha, calibration_steps=sample_steps_from_sections(
                sections)),
            detector=ContactDetector(), estimator=estimator))
    if options.force_mode and all(f.estimator is None for f in out):
        from biotac_calib.core.errors import CalibrationFileError

        what = "contact and pdc sections (sweep-exponent, fit-pdc)" if options.estimator == \
            "idw" else "learned section (fit-learned)"
        raise CalibrationFileError(
            f"the calibration has no {what} for {' or '.join(options.fingers)}, so the grip "
            "cannot be held in newtons; fit them, or hold a pdc target (`target_pdc`)")
    return out, notes


def simulate_grasp_job(calibration: Calibration, options: SimulateGraspOptions | None = None,
                       *, sensor_model: SensorModel | None = None,
                       progress: Callable[[float], None] | None = None) -> GraspSimRun:
    """Run the closed-loop grasp with ``calibration`` and score it.

    Args:
        calibration: The calibration under test (temperature, and for a target in newtons the
            sections of ``options.estimator``: contact + pdc, or learned) of ff and/or th.
        options: Target, estimator, object, seeds, duration.
        sensor_model: The fingertips respond as this probed sensor did
            (``sim.sensor_model``; both fingers, a finger that was not probed as the probed
            one), touching where its probe pressed; None: the built-in hand of
            ``options.hand_seed``.
        progress: Called with the simulated seconds done, about every simulated 0.5 s.

    Raises:
        CalibrationFileError: No finger has the sections the estimator needs.
        OptionError: A cold start with a sensor model.
    """
    options = options if options is not None else SimulateGraspOptions()
    fingers, notes = _fingers(calibration, options, sensor_model)
    setup = GraspSetup.draw(options.seed, sensor_model)
    obj = OBJECTS[options.object]
    plant = Plant(obj=obj, dt_s=1.0 / CONTROL_HZ)
    ctl = TactileController(plant.joints, target=options.target,
                            gains=gains_for_unit(options.force_mode, options.target),
                            dt_s=plant.dt_s)
    n = round(options.duration_s * CONTROL_HZ)
    m = -(-n // TACTILE_EVERY)
    t_s = np.arange(n) / CONTROL_HZ
    tt = np.arange(m, dtype=np.float64) * (TACTILE_EVERY / CONTROL_HZ)
    pdc = np.full((m, 2), np.nan)
    est = np.full((m, 2), np.nan)
    contact = np.zeros((m, 2), bool)
    state = np.zeros((m, 2), bool)
    close_at = round(options.close_at_s * CONTROL_HZ)
    release_at = -1 if options.release_at_s is None else round(options.release_at_s * CONTROL_HZ)
    flags = (False, False)
    grip: float | None = None
    coupling = _coupling()
    # the loop keeps plain Python floats: numpy element access costs more than the physics
    rows: list[tuple[float, float, float, float, float, float, float]] = []
    record = rows.append
    points = [setup.contact_mm[i] for i in range(2)]
    gains = [(float(setup.press_gain[i]), float(setup.pdc_press_gain[i])) for i in range(2)]
    state_q, state_dq = plant.state.q, plant.state.dq
    thresholds: dict[str, float] = {}
    for k in range(n):
        if k == close_at:
            # contact()'s thresholds follow each sensor's own noise, measured while open
            j = k // TACTILE_EVERY
            for i, fg in enumerate(fingers):
                sigma = idle_noise_counts(pdc[OPEN_NOISE_SKIP:j, i],
                                          np.ones(max(0, j - OPEN_NOISE_SKIP), bool),
                                          min_samples=OPEN_NOISE_MIN)
                fg.detector.configure(contact_config_for_noise(sigma))
                thresholds[FINGERS[i]] = fg.detector.config.on_counts
            ctl.set_command(0.0)
        elif k == release_at:
            ctl.set_command(1.0)
        if k % TACTILE_EVERY == 0:
            j = k // TACTILE_EVERY
            f_now = plant.forces_n
            values = []
            for i, fg in enumerate(fingers):
                raw = fg.stepper.step(
                    f_now[i], points[i], press_gain=gains[i][0], pdc_press_gain=gains[i][1],
                    object_c=obj.temperature_c,
                    coupling_per_s=coupling if f_now[i] > TOUCH_N else 0.0)
                out = fg.pipeline.step(raw.electrodes, raw.pdc, raw.tdc)
                p = float(out.normalized_pdc)
                touch = fg.detector.step(p)
                pdc[j, i], state[j, i], contact[j, i] = p, out.state_contact, touch
                value = math.nan
                if fg.estimator is not None:
                    value = fg.estimator.estimate(out.normalized_electrodes, p)[0] if touch else 0.0
                    est[j, i] = value
                values.append(value if options.force_mode else p)
            flags = (bool(contact[j, 0]), bool(contact[j, 1]))
            have = [v for v in values if not math.isnan(v)]
            grip = sum(have) / len(have) if have else None
            if progress is not None and j % 50 == 0:
                progress(k / CONTROL_HZ)
        e = ctl.update(state_q, state_dq, flags, grip)
        plant.step(e)
        f = plant.forces_n
        record((state_q[0], state_q[1], e[0], e[1], f[0], f[1], plant.state.x_obj))
    table = np.array(rows, dtype=np.float64).reshape(n, 7)
    q, eff, force = table[:, 0:2], table[:, 2:4], table[:, 4:6]
    x_obj = table[:, 6] * 1000.0
    grip_est = np.nanmean(est, axis=1) if options.force_mode else np.mean(pdc, axis=1)
    phases = _phases(options, tt, contact, grip_est)
    metrics, reasons = _score(options, t_s, force, x_obj, tt, contact, phases, grip_est, state,
                              broken=plant.state.broken)
    metrics["contact_on_counts"] = thresholds
    metrics["sensor"] = (f"built-in hand (seed {options.hand_seed})" if sensor_model is None
                         else sensor_model.describe())
    return GraspSimRun(t_s=t_s, q_rad=q, effort_nm=eff, true_force_n=force, object_mm=x_obj,
                       tactile_t_s=tt, pdc=pdc, force_estimate_n=est, contact=contact,
                       state_contact=state, phases=phases, metrics=metrics, reasons=reasons,
                       notes=notes, options=options)


def _coupling() -> float:
    from biotac_calib.sim.common import GRASP_COUPLING_PER_S

    return float(GRASP_COUPLING_PER_S)


def _first(mask: npt.ArrayLike) -> int | None:
    idx = np.flatnonzero(np.asarray(mask))
    return int(idx[0]) if idx.size else None


def _before(t: FloatArray, release_s: float | None) -> int:
    """Samples before the release (all without one)."""
    return t.size if release_s is None else int(np.searchsorted(t, release_s))


def _entered_for_good(inside: BoolArray, start: int) -> int | None:
    """First index >= ``start`` from which ``inside`` holds to the end (None: never)."""
    if start >= inside.size or not inside[-1]:
        return None
    outside = np.flatnonzero(~inside[start:])
    return start if outside.size == 0 else start + int(outside[-1]) + 1


def _phases(options: SimulateGraspOptions, tt: FloatArray, contact: BoolArray,
            grip_est: FloatArray) -> list[dict[str, Any]]:
    """The five phases of fig. 4.4 as the controller saw them."""
    starts: dict[str, float | None] = dict.fromkeys(PHASES)
    starts["open"] = 0.0
    starts["closing"] = options.close_at_s
    one, both = _first(contact.any(axis=1)), _first(contact.all(axis=1))
    starts["first_contact"] = None if one is None else float(tt[one])
    if both is not None:
        starts["both_in_contact"] = float(tt[both])
        band = np.abs(np.nan_to_num(grip_est, nan=-1e9) - options.target) <= (
            HOLD_BAND_REL * options.target)
        band = band[:_before(tt, options.release_at_s)]
        hold = _entered_for_good(band, both)
        starts["holding"] = None if hold is None else float(tt[hold])
    return [{"name": name, "start_s": None if s is None else round(s, 3)}
            for name, s in starts.items()]


def _idle_from(busy: BoolArray, start: int) -> int | None:
    """First index >= ``start`` from which ``busy`` stays False (None: it never does)."""
    return _entered_for_good(~busy, start)


def _release_reasons(options: SimulateGraspOptions, tt: FloatArray, contact: BoolArray,
                     state: BoolArray, metrics: dict[str, Any]) -> list[str]:
    """After the release both sensors must be idle again within ``idle_within_s``: contact()
    (the fingers let go) and the normalization's state (the offset is re-taken, so the next
    grasp starts from a true zero; thesis situation 5 when it is not)."""
    assert options.release_at_s is not None
    k = int(np.searchsorted(tt, options.release_at_s))
    reasons = []
    out: dict[str, Any] = {}
    for name, busy in (("contact", contact), ("state", state)):
        for i, f in enumerate(FINGERS):
            idle = _idle_from(busy[:, i], k)
            out[f"{f}_{name}"] = None if idle is None else round(float(tt[idle]) -
                                                                 options.release_at_s, 3)
    metrics["idle_after_release_s"] = out
    late = sorted(key for key, v in out.items() if v is None or v > options.idle_within_s)
    if late:
        reasons.append(f"after the release at {options.release_at_s:g} s, "
                       + ", ".join(late).replace("_contact", " contact()").replace(
                           "_state", " normalization state")
                       + f" did not return to idle within {options.idle_within_s:g} s (an "
                       "offset that is never re-taken: drift the calibration does not "
                       "compensate, thesis situation 5)")
    return reasons


def _latency_ms(t_s: FloatArray, force: FloatArray, tt: FloatArray, contact: BoolArray,
                i: int) -> float | None:
    touch, seen = _first(force[:, i] > TOUCH_N), _first(contact[:, i])
    if touch is None or seen is None:
        return None
    return round(1000.0 * (float(tt[seen]) - float(t_s[touch])), 1)


def _score(options: SimulateGraspOptions, t_s: FloatArray, force: FloatArray, x_obj: FloatArray,
           tt: FloatArray, contact: BoolArray, phases: list[dict[str, Any]],
           grip_est: FloatArray, state: BoolArray, *, broken: bool
           ) -> tuple[dict[str, Any], list[str]]:
    end = _before(t_s, options.release_at_s)
    tend = _before(tt, options.release_at_s)
    grip = force[:end].mean(axis=1)
    target, tol = options.target, options.tolerance_rel
    t_hold, tt_hold = t_s[:end], tt[:tend]
    steady = t_hold >= t_hold[-1] - STEADY_WINDOW_S
    start = {p["name"]: p["start_s"] for p in phases}
    both_s = start["both_in_contact"]
    reasons: list[str] = []
    ss_force = float(grip[steady].mean())
    displacement = float(np.max(np.abs(x_obj)))
    metrics: dict[str, Any] = {
        "mode": "force" if options.force_mode else "pdc",
        "target_force_n": options.target_force_n, "target_pdc": options.target_pdc,
        "estimator": options.estimator if options.force_mode else None,
        "object": options.object, "seed": options.seed, "cold_start": options.cold_start,
        "steady_state_force_n": round(ss_force, 4),
        "steady_state_estimate": round(float(np.nanmean(
            grip_est[:tend][tt_hold >= tt_hold[-1] - STEADY_WINDOW_S])), 4),
        "object_displacement_mm": round(displacement, 3),
        "max_force_n": round(float(force.max()), 4),
        "object_broken": broken,
        "contact_latency_ms": {f: _latency_ms(t_s, force, tt, contact, i)
                               for i, f in enumerate(FINGERS)},
        "phases": phases,
    }
    if both_s is None:
        reasons.append("the fingers never both touched the object")
        value, t_ref, k0 = None, None, len(t_s)
    elif options.force_mode:
        value, t_ref, k0 = grip, t_hold, int(np.searchsorted(t_hold, both_s))
    else:
        value, t_ref, k0 = grip_est[:tend], tt_hold, int(np.searchsorted(tt_hold, both_s))
    settle = None
    if value is not None and t_ref is not None:
        inside = np.abs(np.nan_to_num(value, nan=-1e9) - target) <= tol * target
        enter = _entered_for_good(inside, k0)
        settle = None if enter is None or both_s is None else round(float(t_ref[enter]) - both_s, 3)
    metrics["settling_time_s"] = settle
    if options.force_mode:
        err = abs(ss_force - target) / target
        metrics["steady_state_error_rel"] = round(err, 4)
        after = grip[int(np.searchsorted(t_s, both_s)):] if both_s is not None else grip[:0]
        metrics["overshoot_rel"] = round(max(0.0, float(after.max()) / target - 1.0), 4) if (
            after.size) else None
        if err > tol:
            reasons.append(f"the held force is {ss_force:.3f} N, {100 * err:.0f} % off the "
                           f"{target:g} N target (allowed {100 * tol:.0f} %): the force estimate "
                           "is off")
    else:
        metrics["steady_state_error_rel"] = None
        metrics["overshoot_rel"] = None
    if settle is None and both_s is not None:
        reasons.append(f"the grip never settled within {100 * tol:.0f} % of the target")
    if displacement >= options.max_displacement_mm:
        reasons.append(f"the object moved {displacement:.2f} mm (allowed "
                       f"{options.max_displacement_mm:g} mm): a finger pushed it before the "
                       "other touched, or the fingers pushed unequally")
    if options.release_at_s is not None:
        reasons += _release_reasons(options, tt, contact, state, metrics)
    if broken:
        reasons.append(f"the {options.object} object broke (grip above its "
                       f"{OBJECTS[options.object].break_force_n:g} N)")
    metrics["calibration_ok"] = not reasons
    return metrics, reasons


