"""``biotac-calib replay-grasp``: a recorded grasp through the pipeline and algorithm 1's
decision logic, offline.

Per finger: the pipeline as ``replay`` runs it, contact() (``pipeline.contact``) with its onsets
and releases, and the calibration's force estimate where the finger has one. The controller's
view per tactile sample: the phase (open, first_contact, both_in_contact, holding; ``closing``
needs the gripper command, which a tactile recording does not hold) and the mode and effort
each finger would have been given (position control: no effort without the joint states;
stopped: 0; force control: the PI grip command times the finger's lever).

contact()'s thresholds follow each finger's own noise: the standard deviation of its tared
pdc over the samples the normalization state machine calls idle
(``pipeline.contact_detector.idle_noise_counts``) sets ``on_counts`` at 5 of them, never
below the defaults (``contact_config_for_noise``); the summary says the thresholds used.

The phase track has hysteresis. ``holding`` begins once both fingers have been in contact and
the grip estimate (the pdc mean without a force calibration) has stayed within
``hold_band_rel`` of its mean over the last ``HOLD_WINDOW_S``; that mean is the held level.
It ends at once when a finger loses contact, and otherwise only when the grip has been
farther than ``HOLD_EXIT_FACTOR`` x ``hold_band_rel`` from the held level for
``HOLD_WINDOW_S`` in a row; holding again then needs a steady window wholly after that
moment. The track is causal (what a controller knows at that sample).

What the run is scored against:

* a ``synth grasp`` truth file beside the recording: the true contact times (the force
  crossing the skin's touch threshold, 0.05 N, on the raised-cosine press shape it records)
  and forces: onset and release errors per finger, force error in contact;
* a wrench topic (an instrumented object: an F/T sensor in the grasped object): the grip
  estimate against its measured normal force while holding (mean |error|, N) and the grasp's
  first contact() onset and last release against the wrench's rise and fall (ms); how the
  normal force, the rises and the falls are found: ``grasp.grasp_wrench``;
* neither: replayed and shown, not scored (``summary["scored_by"]`` None).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import numpy.typing as npt

from biotac_calib.core.saved_runs import SavedRun
from biotac_calib.grasp.controller import PHASES, TactileController, gains_for_unit
from biotac_calib.grasp.plant import FF_J3, TH_J5
from biotac_calib.options import ReplayGraspOptions

if TYPE_CHECKING:
    from biotac_calib.calibration import Calibration
    from biotac_calib.ingest.recording import Recording

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

TOUCH_N = 0.05
"""The touch threshold of the forward model (the truth's contact begins above it)."""
HOLD_WINDOW_S = 0.3
"""The grip counts as held once it has stayed within the band over this long, and stops
counting once it has been outside the wider band this long."""
HOLD_EXIT_FACTOR = 2.0
"""Holding ends only when the grip leaves this many times the entry band (hysteresis)."""
NO_FORCE_TRUTH = ("no force truth in this recording: record with an instrumented object to "
                  "score it")
"""What a recording without a truth file or a wrench topic says (it is replayed, not scored)."""
MODES = ("position", "stopped", "force")
"""A finger's controller mode per sample (``mode`` arrays hold the index)."""


@dataclass(frozen=True)
class GraspReplayRun(SavedRun):
    """What ``replay_grasp_job`` found.

    Attributes:
        fingers: The two fingers (first finger, thumb).
        t_s: Tactile sample times (s from the recording's first message), m (the first
            finger's clock; the thumb's samples are matched to it by time).
        pdc: Normalized pdc, m x 2.
        force_estimate_n: Force estimate, m x 2 (NaN: no force calibration).
        contact: contact() per finger, m x 2.
        state_contact: The normalization state machine's contact state, m x 2.
        phase: Phase index (into ``controller.PHASES``) per sample, m.
        mode: Controller mode per finger (index into ``MODES``), m x 2.
        effort_nm: Effort the controller would have commanded (NaN in position control), m x 2.
        true_force_n: True force per finger where a truth file gives it, m x 2 (else NaN).
        summary: The ``--json`` object.
        notes: What the run assumed.
        options: The options.
    """

    KIND: ClassVar[str] = "replay-grasp"

    fingers: tuple[str, str]
    t_s: FloatArray
    pdc: FloatArray
    force_estimate_n: FloatArray
    contact: BoolArray
    state_contact: BoolArray
    phase: IntArray
    mode: IntArray
    effort_nm: FloatArray
    true_force_n: FloatArray
    summary: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    options: ReplayGraspOptions = field(default_factory=ReplayGraspOptions)

    @property
    def phases(self) -> list[dict[str, Any]]:
        return list(self.summary["phases"])

    def json_summary(self) -> dict[str, Any]:
        """The ``--json`` object (``summary``, as ``summary.json`` holds it)."""
        return dict(self.summary)

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """None: a replayed grasp writes no calibration."""
        return {}

    def summary_lines(self) -> list[str]:
        """What the command prints without ``--json``."""
        lines = []
        for f, s in self.summary["fingers"].items():
            on = ", ".join(f"{x:.2f}" for x in s["contact_onsets_s"]) or "-"
            lines.append(f"{f}: {len(s['contact_onsets_s'])} contacts, onsets at {on} s")
            err = s.get("onset_error_ms")
            if err:
                lines.append(f"{f}: onset error vs truth: median {err['median_abs']:.0f} ms, "
                             f"max {err['max_abs']:.0f} ms; release: median "
                             f"{s['release_error_ms']['median_abs']:.0f} ms")
            if s.get("force_error_n"):
                fe = s["force_error_n"]
                lines.append(f"{f}: force error in contact: mean {fe['mean_abs']:.3f} N, median "
                             f"{fe['median_abs']:.3f} N")
            th = s.get("contact_thresholds")
            if th:
                noise = ("no idle noise measured" if th["idle_noise_counts"] is None else
                         f"idle noise {th['idle_noise_counts']:.2f} counts")
                lines.append(f"{f}: contact() thresholds on {th['on_counts']:g} / off "
                             f"{th['off_counts']:g} counts ({noise})")
        w = self.summary.get("wrench")
        if w:
            lines.append(f"wrench {w['topic']}: {w['rises']} rises above {w['threshold_n']:.3f} N "
                         f"(idle noise {w['noise_n']:.4f} N)")
            ge = w.get("grip_error_n")
            if ge:
                lines.append(f"grip vs the wrench while holding: mean {ge['mean_abs']:.3f} N, "
                             f"median {ge['median_abs']:.3f} N ({ge['samples']} samples)")
            for key, what in (("onset_error_ms", "first onset"), ("release_error_ms",
                                                                  "last release")):
                e = w.get(key)
                if e and e["median_abs"] is not None:
                    lines.append(f"{what} vs the wrench: median {e['median_abs']:.0f} ms, max "
                                 f"{e['max_abs']:.0f} ms, {e['missed']} of {e['events']} missed")
        counts: dict[str, int] = {}
        for p in self.phases:
            counts[p["name"]] = counts.get(p["name"], 0) + 1
        lines.append("phases: " + ", ".join(f"{n} x{c}" for n, c in counts.items()))
        if not self.summary.get("scored_by"):
            lines.append(NO_FORCE_TRUTH)
        return lines


def _intervals_s(states: BoolArray, t_ns: IntArray, t0_ns: int) -> list[list[float | None]]:
    """``pipeline.contact.contact_intervals`` in seconds from ``t0_ns`` (release None: the
    recording ends in contact)."""
    from biotac_calib.pipeline.contact_detector import contact_intervals

    def s(t: int | None) -> float | None:
        return None if t is None else round((t - t0_ns) * 1e-9, 3)

    return [[s(on), s(off)] for on, off in contact_intervals(states, t_ns)]


def _phase_track(contact: BoolArray, grip: FloatArray, band: float, hold_n: int) -> IntArray:
    """Phase index per sample from the contacts and the grip, with hysteresis.

    ``holding`` (4) begins at the sample where both fingers have been in contact and the grip
    has stayed within ``band`` of its mean over the last ``hold_n`` samples (that mean is the
    held level); it ends when a finger lets go, or after ``hold_n`` samples in a row farther
    than ``HOLD_EXIT_FACTOR * band`` from the held level, and then begins again only on a
    window wholly after that sample (a grip that settled at another level is held again
    ``hold_n`` samples later, not at once).
    """
    one = np.asarray(contact.any(axis=1), dtype=bool)
    both = np.asarray(contact.all(axis=1), dtype=bool)
    phase = np.where(both, 3, np.where(one, 2, 0)).astype(np.int64)
    m = grip.size
    if hold_n > m or not both.any():
        return phase
    g = np.nan_to_num(np.asarray(grip, dtype=np.float64), nan=0.0)
    win = np.lib.stride_tricks.sliding_window_view(g, hold_n)  # window k ends at k + hold_n - 1
    level = win.mean(axis=1)
    spread = np.max(np.abs(win - level[:, None]), axis=1)
    both_run = np.convolve(both.astype(np.int64), np.ones(hold_n, np.int64), "valid") == hold_n
    enter = np.zeros(m, dtype=bool)
    enter[hold_n - 1:] = both_run & (spread <= band * np.abs(level)) & (np.abs(level) > 0)
    held_level = np.full(m, np.nan)
    held_level[hold_n - 1:] = level
    exit_band = HOLD_EXIT_FACTOR * band
    holding, ref, out_run, left = False, 0.0, 0, -hold_n
    for k in np.flatnonzero(both).tolist():  # holding needs both in contact
        if k == 0 or not both[k - 1]:  # a finger had let go: holding ended there
            holding, out_run = False, 0
        if not holding:
            # after the grip left its level, the new window must lie wholly after that
            if enter[k] and k - left >= hold_n:
                holding, ref, out_run = True, float(held_level[k]), 0
        else:
            out_run = out_run + 1 if abs(g[k] - ref) > exit_band * abs(ref) else 0
            if out_run >= hold_n:
                holding, out_run, left = False, 0, k
        if holding:
            phase[k] = 4
    return phase


def _phase_list(phase: IntArray, t_s: FloatArray) -> list[dict[str, Any]]:
    change = np.flatnonzero(np.diff(phase) != 0) + 1
    starts = np.concatenate([[0], change])
    return [{"name": PHASES[int(phase[i])], "start_s": round(float(t_s[i]), 3)} for i in starts]


def _offline_efforts(contact: BoolArray, grip: FloatArray, options: ReplayGraspOptions,
                     dt_s: float) -> tuple[IntArray, FloatArray]:
    """Mode and effort of each finger as algorithm 1 would have chosen them."""
    joints = (FF_J3, TH_J5)
    ctl = TactileController(joints, target=options.target_force_n,
                            gains=gains_for_unit(True, options.target_force_n), dt_s=dt_s)
    m = contact.shape[0]
    mode = np.zeros((m, 2), np.int64)
    effort = np.full((m, 2), np.nan)
    zero = [0.0, 0.0]
    for k in range(m):
        c = (bool(contact[k, 0]), bool(contact[k, 1]))
        g = None if math.isnan(grip[k]) else float(grip[k])
        e = ctl.update(zero, zero, c, g)
        for i in range(2):
            if c[0] and c[1]:
                mode[k, i], effort[k, i] = 2, e[i]
            elif c[i]:
                mode[k, i], effort[k, i] = 1, 0.0
    return mode, effort


def _truth_forces(truth: Mapping[str, Any], finger: str, t_rel_s: FloatArray
                  ) -> tuple[FloatArray, list[float], list[float]] | None:
    """True force of ``finger`` at ``t_rel_s`` (s from the recording start) from a grasp truth
    file, and its true touch onsets and releases (the 0.05 N crossings)."""
    from biotac_calib.sim.common import press_force

    presses = [p for p in truth.get("presses", []) if p.get("sensor") == finger]
    if not presses or truth.get("scenario") != "grasp":
        return None
    presses.sort(key=lambda p: p["start_rel_ns"])
    start = np.array([p["start_rel_ns"] * 1e-9 for p in presses])
    rise = np.array([float(p["rise_s"]) for p in presses])
    hold = np.array([float(p["hold_s"]) for p in presses])
    fall = np.array([float(p["fall_s"]) for p in presses])
    peak = np.array([float(p["force_peak_n"]) for p in presses])
    force, _ = press_force(t_rel_s, start, rise, hold, fall, peak)
    # the 0.05 N crossings of the raised cosine, exactly (a dip never reaches 0.05 N: peaks are
    # at least 0.5 N and dips at most 40 %)
    a = np.arccos(np.clip(1.0 - 2.0 * TOUCH_N / peak, -1.0, 1.0)) / np.pi
    onsets = (start + a * rise).tolist()
    releases = (start + rise + hold + (1.0 - a) * fall).tolist()
    return force, onsets, releases


def _errors_ms(found: list[float], true: list[float]) -> dict[str, float | int | None] | None:
    """Each true event's nearest found event: median and largest |error| (ms) and the count
    of true events with none within 0.5 s."""
    if not true:
        return None
    f = np.asarray(found, dtype=np.float64)
    errs, missed = [], 0
    for t in true:
        d = f - t
        if f.size == 0 or np.min(np.abs(d)) > 0.5:
            missed += 1
            continue
        errs.append(float(d[np.argmin(np.abs(d))]) * 1000.0)
    a = np.abs(np.asarray(errs)) if errs else np.zeros(0)
    return {"median_abs": round(float(np.median(a)), 1) if a.size else None,
            "max_abs": round(float(a.max()), 1) if a.size else None,
            "mean": round(float(np.mean(errs)), 1) if errs else None,
            "events": len(true), "missed": missed}


def replay_grasp_job(recording: Recording, calibration: Calibration,
                     options: ReplayGraspOptions | None = None, *,
                     truth: Mapping[str, Any] | None = None) -> GraspReplayRun:
    """Replay a recorded grasp through the pipeline, contact() and algorithm 1's decisions.

    Args:
        recording: The grasp (both fingers' tactile streams).
        calibration: Temperature (and force sections where the fingers have them).
        options: Fingers, estimator, offline target.
        truth: A ``synth grasp`` truth file's data, to score against.

    Raises:
        UnknownSensorError: A finger the recording does not have.
    """
    from biotac_calib.calibration import temperature_alphas
    from biotac_calib.core.errors import UnknownSensorError, param
    from biotac_calib.estimators import ForceEstimator
    from biotac_calib.grasp.grasp_wrench import rate_hz, wrench_score
    from biotac_calib.options.pipeline_config import DEFAULT_CONFIG
    from biotac_calib.pipeline.contact_detector import (
        DEFAULT_CONTACT,
        IDLE_GUARD_S,
        contact_config_for_noise,
        contact_states,
        idle_noise_counts,
        idle_samples,
    )
    from biotac_calib.pipeline.electrode_stage import steps_from_sections
    from biotac_calib.pipeline.replay import replay

    opts = options if options is not None else ReplayGraspOptions()
    missing = [f for f in opts.fingers if f not in recording.sensors]
    if missing:
        ids = ", ".join(recording.sensors) or "none"
        raise UnknownSensorError(f"no BioTac sensor {missing[0]!r} in the recording (sensors: "
                                 f"{ids}); name the first finger and the thumb with "
                                 f"{param('fingers')}")
    streams = [recording.sensor(f) for f in opts.fingers]
    t0 = int(recording.start_ns)
    t_ns = np.asarray(streams[0].t_ns, dtype=np.int64)
    t_s = ((t_ns - t0) * 1e-9).astype(np.float64)
    m = t_s.size
    cols: dict[str, FloatArray] = {k: np.full((m, 2), np.nan) for k in ("pdc", "force", "true")}
    contact = np.zeros((m, 2), bool)
    state = np.zeros((m, 2), bool)
    fingers_out: dict[str, Any] = {}
    needs = ("contact", "pdc") if opts.estimator == "idw" else ("learned",)
    # the truth's times count from its own recording start
    shift = ((int(truth.get("recording_start_t_ns", t0)) - t0) * 1e-9) if truth else 0.0
    alphas, notes = temperature_alphas(calibration, {f: s.n_electrodes for f, s in
                                                     zip(opts.fingers, streams, strict=True)},
                                       source="the calibration")
    for i, (f, s) in enumerate(zip(opts.fingers, streams, strict=True)):
        sections = calibration.sensors.get(f, {})
        alpha = alphas[f]
        r = replay(s, alpha=alpha, config=DEFAULT_CONFIG,
                   calibration_steps=steps_from_sections(sections))
        # the thumb's samples matched to the first finger's clock (same rate on one bus)
        t_f = (np.asarray(s.t_ns, dtype=np.int64) - t0) * 1e-9
        idx = np.clip(np.searchsorted(t_f, t_s, side="right") - 1, 0, t_f.size - 1)
        pdc = np.asarray(r.normalized_pdc)[idx]
        cols["pdc"][:, i] = pdc
        # contact()'s thresholds from this finger's own idle noise
        rate = rate_hz(np.asarray(s.t_ns, dtype=np.int64))
        noise = idle_noise_counts(r.normalized_pdc, idle_samples(
            r.contact, guard_samples=round(IDLE_GUARD_S * rate)))
        cfg = contact_config_for_noise(noise)
        if noise is None:
            notes.append(f"{f}: too few idle samples to measure its noise: contact() uses the "
                         f"default thresholds ({DEFAULT_CONTACT.on_counts:g} / "
                         f"{DEFAULT_CONTACT.off_counts:g} counts)")
        elif cfg != DEFAULT_CONTACT:
            notes.append(f"{f}: idle tared pdc noise {noise:.2f} counts: contact() thresholds "
                         f"raised to {cfg.on_counts:g} / {cfg.off_counts:g} counts (5 of its "
                         f"standard deviations; the defaults {DEFAULT_CONTACT.on_counts:g} / "
                         f"{DEFAULT_CONTACT.off_counts:g} are the floor)")
        contact[:, i] = contact_states(np.asarray(r.normalized_pdc), cfg)[idx]
        state[:, i] = np.asarray(r.contact)[idx]
        missing = [x for x in needs if sections.get(x) is None]
        if missing:
            notes.append(f"{f}: no {' or '.join(missing)} section, so no force estimate (its "
                         "contacts and phases still are)")
        else:
            est = ForceEstimator.from_calibration(
                sections, kind="learned" if opts.estimator == "learned" else "idw")
            force, _ = est.estimate_many(np.asarray(r.normalized_electrodes)[idx], pdc)
            cols["force"][:, i] = np.where(contact[:, i], force, 0.0)
        spans = _intervals_s(contact[:, i], t_ns, t0)
        onsets = [float(a) for a, _ in spans if a is not None]
        releases = [float(b) for _, b in spans if b is not None]
        entry: dict[str, Any] = {
            "contact_onsets_s": onsets, "contact_releases_s": releases,
            "state_contacts_s": _intervals_s(state[:, i], t_ns, t0),
            "contact_thresholds": {"idle_noise_counts": None if noise is None else
                                   round(noise, 4), "on_counts": cfg.on_counts,
                                   "off_counts": cfg.off_counts}}
        tr = _truth_forces(truth, f, t_s - shift) if truth is not None else None
        if tr is not None:
            cols["true"][:, i], t_on, t_off = tr
            t_on, t_off = [t + shift for t in t_on], [t + shift for t in t_off]
            entry["onset_error_ms"] = _errors_ms(onsets, t_on)
            entry["release_error_ms"] = _errors_ms(releases, t_off)
            both = contact[:, i] & np.isfinite(cols["force"][:, i])
            if both.any():
                e = np.abs(cols["force"][both, i] - cols["true"][both, i])
                entry["force_error_n"] = {"mean_abs": round(float(e.mean()), 4),
                                          "median_abs": round(float(np.median(e)), 4),
                                          "samples": int(e.size)}
        fingers_out[f] = entry
    have = np.isfinite(cols["force"])
    count = have.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        grip = np.where(count > 0, np.where(have, cols["force"], 0.0).sum(axis=1) / count,
                        np.nan)
    dt = float(np.median(np.diff(t_s))) if m > 1 else 0.01
    hold_n = max(1, round(HOLD_WINDOW_S / dt))
    steady_source = grip if np.isfinite(grip).any() else cols["pdc"].mean(axis=1)
    phase = _phase_track(contact, steady_source, opts.hold_band_rel, hold_n)
    mode, effort = _offline_efforts(contact, grip, opts, dt)
    wrench = None
    if recording.wrench is not None and len(recording.wrench):
        wrench = wrench_score(recording.wrench, t_ns, t0, contact, grip, phase, fingers_out)
        if wrench is None:
            notes.append(f"wrench {recording.wrench.topic}: too few samples without contact to "
                         "tare it, so the grasp is not scored against it")
    scored = "truth file" if truth is not None and any(
        "onset_error_ms" in e for e in fingers_out.values()) else (
        "wrench" if wrench is not None else None)
    if scored is None:
        notes.append(NO_FORCE_TRUTH)
    summary = {"fingers": fingers_out, "phases": _phase_list(phase, t_s),
               "estimator": opts.estimator, "samples": m, "scored_by": scored,
               "wrench": wrench}
    return GraspReplayRun(fingers=opts.fingers, t_s=t_s, pdc=cols["pdc"],
                          force_estimate_n=cols["force"], contact=contact, state_contact=state,
                          phase=phase, mode=mode, effort_nm=effort, true_force_n=cols["true"],
                          summary=summary, notes=notes, options=opts)




def grasp_truth(recording: Path) -> dict[str, Any] | None:
    """The truth file beside a ``synth grasp`` recording (None: none, or not a grasp's).

    Raises:
        RecordingError: A truth file that is not valid YAML.
    """
    from biotac_calib.core.sidecars import sidecar_paths

    path = sidecar_paths(recording)[1]
    if not path.is_file():
        return None
    import yaml

    from biotac_calib.core.errors import RecordingError

    try:
        from biotac_calib.core.yamlio import load_yaml

        data = load_yaml(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise RecordingError(f"{path}: not a text truth file; remove it or write it again with "
                             "biotac-calib synth") from None
    except yaml.YAMLError as exc:
        from biotac_calib.core.yamlio import yaml_error_text

        raise RecordingError(f"truth file {path}" + yaml_error_text(
            exc, way_out="remove it or write it again with biotac-calib synth")) from None
    return data if isinstance(data, dict) and data.get("scenario") == "grasp" else None
