"""The grasp scenario: ff and th closing on objects, holding them, sometimes slipping."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import OptionError
from biotac_calib.core.geometry import nearest_electrodes, project_to_surface
from biotac_calib.sim.common import (
    GRASP_COUPLING_PER_S,
    MAX_ON_BEFORE_S,
    ScenarioParams,
    base_truth,
    check_count,
    check_number,
    noise_scaled,
    press_force,
    resolve_params,
    scenario_rng,
    simulate_hand,
    surface_points_near,
)
from biotac_calib.sim.model import ContactTrack, sample_hand
from biotac_calib.sim.synth_recording import (
    DEFAULT_RIG,
    FT_FRAME,
    START_T_NS,
    WRENCH_TOPIC,
    Synthesis,
    SynthResult,
    WrenchData,
    check_format,
    grid_ns,
    log_times,
    write_synthesis,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

GRASP_SENSORS = ("ff", "th")
"""The fingers that grasp."""


@dataclass(frozen=True, kw_only=True)
class GraspParams(ScenarioParams):
    """Parameters of the grasp session (and, inherited, ``seed`` and ``unplugged``).

    Attributes:
        grasps: Number of grasps, 1..1000.
        rate_hz: Tactile rate, in [1, 1000].
        on_before_s: Seconds the sensors were powered before the recording.
        noise_scale: Every white-noise constant of the forward model (electrodes, pdc, tdc,
            tac, pac) times this, in [0.1, 10]: 1 is the built-in sensor, 0.5 a quieter one,
            2 a noisier one.
        wrench: Also record an instrumented object: an F/T sensor inside the grasped object
            whose normal force is the grip (the mean of the ff and th normal forces).
        wrench_rate_hz: The object's F/T rate, in [1, 10000].
        ft_noise_n: The object's F/T force noise (N, standard deviation per axis), in [0, 1].
    """

    grasps: int = 12
    rate_hz: float = 100.0
    on_before_s: float = 3600.0
    noise_scale: float = 1.0
    wrench: bool = False
    wrench_rate_hz: float = 250.0
    ft_noise_n: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        check_count("grasps", self.grasps, 1, 1000)
        if any(s in self.unplugged for s in GRASP_SENSORS):
            raise OptionError("unplugged", "cannot hold ff or th: the grasp uses them")
        check_number("rate_hz", self.rate_hz, 1, 1000, unit=" Hz")
        check_number("on_before_s", self.on_before_s, 0, MAX_ON_BEFORE_S, unit=" s")
        check_number("noise_scale", self.noise_scale, 0.1, 10)
        if not isinstance(self.wrench, bool):
            raise OptionError("wrench", f"must be true or false, not {self.wrench!r}")
        check_number("wrench_rate_hz", self.wrench_rate_hz, 1, 10000, unit=" Hz")
        check_number("ft_noise_n", self.ft_noise_n, 0, 1, unit=" N")


def build_grasp(params: GraspParams | None = None, **fields: Any) -> Synthesis:
    """Two fingers (ff, th) closing on an object, holding it, sometimes slipping, releasing.

    Per grasp: ff and th touch within 80 ms of each other near the pad centre, the grip force
    rises to 0.5-4 N, holds 2-4 s; in half the grasps a slip (force dip of 20-40 %, contact
    point sliding 1-2.5 mm at ~12 mm/s) happens mid-hold; the object (20-32 C) pulls the
    temperature while held. The other fingers stay idle. ``noise_scale`` scales the forward
    model's noise (``sim.common.noise_scaled``); the hand itself is the seed's.

    With ``wrench``: an F/T sensor inside the grasped object (250 Hz by default, its own clock
    grid 1 ms after the tactile one) measures the grip, the mean of the two fingertips' normal
    forces (the closed loop's true grip), as compression along one axis of its frame (its -z
    tilted by a few degrees: it is mounted by hand), plus a constant bias of ~0.2 N per axis
    and white noise ``ft_noise_n``; the torque is its bias and noise (the grip passes through
    the sensor's axis). Its random stream is its own, so the tactile data are the same with or
    without it.

    Args:
        params: The parameters; default ``GraspParams()``.
        **fields: ``GraspParams`` fields that replace those of ``params``.
    """
    p = resolve_params(GraspParams, params, fields)
    rng = scenario_rng(p.seed, "grasp", 3)
    g = p.grasps
    t_close = rng.uniform(1.0, 1.5, g)
    rise = rng.uniform(0.4, 0.8, g)
    hold = rng.uniform(2.0, 4.0, g)
    fall = rng.uniform(0.3, 0.6, g)
    t_open = rng.uniform(2.5, 4.0, g)
    peak = rng.uniform(0.5, 4.0, g)
    object_c = rng.uniform(20.0, 32.0, g)
    slip = rng.random(g) < 0.5
    slip_at = rng.uniform(0.3, 0.7, g) * hold
    slip_depth = rng.uniform(0.2, 0.4, g)
    lead_in, lead_out = 5.0, 3.0
    span = t_close + rise + hold + fall + t_open
    g0 = lead_in + np.concatenate([[0.0], np.cumsum(span)[:-1]])
    start_ff = g0 + t_close
    delay_th = rng.uniform(0.0, 0.08, g)
    duration = float(g0[-1] + span[-1] + lead_out)
    n = int(np.ceil(duration * p.rate_hz))
    t_rel = np.arange(n) / p.rate_hz
    sensors = GRASP_SENSORS
    contacts: dict[str, ContactTrack] = {}
    presses_truth: list[dict[str, Any]] = []

    def finger_force(t: FloatArray, start: FloatArray, pk: FloatArray
                     ) -> tuple[FloatArray, IntArray, FloatArray, BoolArray]:
        """Force at ``t``, press index, time since the slip began, in a slipping press."""
        force, k = press_force(t, start, rise, hold, fall, pk)
        kk = np.clip(k, 0, None)
        # slip: force dip (raised cosine over 0.4 s) and a 0.15 s slide
        u = t - (start[kk] + rise[kk] + slip_at[kk])
        in_slip = (k >= 0) & slip[kk]
        dip = np.where(in_slip & (u >= 0) & (u < 0.4),
                       slip_depth[kk] * (1 - np.cos(2 * np.pi * np.clip(u / 0.4, 0, 1))) / 2, 0.0)
        return force * (1 - dip), k, u, in_slip

    finger_starts: list[FloatArray] = []
    finger_peaks: list[FloatArray] = []
    for si, s in enumerate(sensors):
        start = start_ff + (delay_th if s == "th" else 0.0)
        pk = peak * np.exp(0.05 * rng.standard_normal(g))
        finger_starts.append(start)
        finger_peaks.append(pk)
        centre = np.where(rng.random(g) < 0.5, 16, 9)  # E17 or E10 (0-based)
        contact = surface_points_near(centre.astype(np.int64), rng, 1.5)
        shift = rng.uniform(1.0, 2.5, g)[:, None] * np.array([[1.0, 0.0, 0.0]])
        gain = np.exp(0.15 * rng.standard_normal(g))
        pgain = np.exp(0.05 * rng.standard_normal(g))
        force, k, u, in_slip = finger_force(t_rel, start, pk)
        kk = np.clip(k, 0, None)
        sliding = in_slip & (u >= 0) & (u < 0.15)
        frac = np.where(in_slip, np.clip(u / 0.15, 0, 1), 0.0)
        point = project_to_surface(contact[kk] + frac[:, None] * shift[kk])
        speed = np.where(sliding, shift[kk, 0] / 0.15, 0.0)
        contacts[s] = ContactTrack(
            force_n=force, point_mm=point, press_gain=gain[kk], pdc_press_gain=pgain[kk],
            slide_mm_s=speed, object_c=object_c[kk], coupling_per_s=np.full(n, GRASP_COUPLING_PER_S))
        near = nearest_electrodes(contact)[0][:, 0] + 1
        for i in range(g):
            s_ns = int(np.rint(start[i] * 1e9))
            e_ns = int(np.rint((start[i] + rise[i] + hold[i] + fall[i]) * 1e9))
            entry: dict[str, Any] = {
                "index": si * g + i, "grasp": i, "sensor": s,
                "start_rel_ns": s_ns, "end_rel_ns": e_ns,
                "start_t_ns": START_T_NS + s_ns, "end_t_ns": START_T_NS + e_ns,
                "rise_s": rise[i], "hold_s": hold[i], "fall_s": fall[i],
                "contact_mm": contact[i], "force_peak_n": pk[i],
                "nearest_electrode": int(near[i]), "object_c": object_c[i],
                "press_gain": gain[i], "pdc_press_gain": pgain[i], "slip": bool(slip[i]),
            }
            if slip[i]:
                entry["slip_start_rel_ns"] = int(np.rint((start[i] + rise[i] + slip_at[i]) * 1e9))
                entry["slip_shift_mm"] = shift[i]
                entry["slip_depth"] = slip_depth[i]
            presses_truth.append(entry)
    hand = sample_hand(p.seed, unplugged=tuple(p.unplugged))
    constants = noise_scaled(p.noise_scale)
    counts = simulate_hand(hand, p.on_before_s + t_rel, contacts, p.seed, "grasp",
                           constants=constants)
    stamps = grid_ns(n, p.rate_hz)
    log = log_times(stamps, scenario_rng(p.seed, "grasp", 4), 0.0015, 0.0003)
    truth = base_truth("grasp", p.seed, hand, n, p.rate_hz, p.on_before_s, constants=constants)
    truth["presses"] = presses_truth
    truth["grasp"] = {"sensors": list(sensors), "grasps": g, "thermal_coupling_per_s": GRASP_COUPLING_PER_S,
                      "slip_dip_s": 0.4, "slip_slide_s": 0.15,
                      "press_shape": "raised cosine rise/hold/fall, times the slip dip"}
    if p.noise_scale != 1.0:
        truth["grasp"]["noise_scale"] = p.noise_scale
    wrench = None
    if p.wrench:
        nw = int(np.ceil(duration * p.wrench_rate_hz))
        tw = 0.001 + np.arange(nw) / p.wrench_rate_hz
        grip = np.mean([finger_force(tw, st, pk)[0]
                        for st, pk in zip(finger_starts, finger_peaks, strict=True)], axis=0)
        rng_w = scenario_rng(p.seed, "grasp", 6)
        tilt = np.deg2rad(rng_w.uniform(2.0, 6.0)) * np.array([1.0, 0.0])
        axis = np.array([np.sin(tilt[0]), np.sin(tilt[1]), -1.0])
        axis = np.round(axis / np.linalg.norm(axis), 6)
        bias_f = np.round(0.2 * rng_w.standard_normal(3), 6)
        bias_t = np.round(0.002 * rng_w.standard_normal(3), 6)
        f_meas = grip[:, None] * axis[None, :] + bias_f + p.ft_noise_n * rng_w.standard_normal(
            (nw, 3))
        t_meas = bias_t + p.ft_noise_n * 0.01 * rng_w.standard_normal((nw, 3))
        w_stamps = START_T_NS + np.rint(tw * 1e9).astype(np.int64)
        wrench = WrenchData(w_stamps, log_times(w_stamps, rng_w, 0.003, 0.0005), f_meas, t_meas)
        truth["wrench"] = {
            "topic": WRENCH_TOPIC, "frame_id": FT_FRAME, "rate_hz": p.wrench_rate_hz,
            "messages": nw, "axis": axis, "bias_force_n": bias_f, "bias_torque_nm": bias_t,
            "noise_force_n": p.ft_noise_n, "noise_torque_nm": p.ft_noise_n * 0.01,
            "meaning": "an F/T sensor inside the grasped object: the grip (mean of the ff and "
                       "th normal forces) as compression along axis, F/T frame",
        }
    return Synthesis("grasp", stamps, log, counts, truth, DEFAULT_RIG, contacts=contacts,
                     wrench=wrench)


def grasp(path: Path | str, *, fmt: str = "bag", params: GraspParams | None = None,
          **fields: Any) -> SynthResult:
    """Write the grasp session at ``path`` (format ``fmt``), then its rig and truth files.

    Args:
        path: Recording to write (``.bag`` / ``.mcap``).
        fmt: Container, see ``biotac_calib.ingest.recording_writer.FORMATS``.
        params: The parameters; default ``GraspParams()``.
        **fields: ``GraspParams`` fields (``seed``, ``grasps``, ...) replacing those of
            ``params``.
    """
    check_format(fmt)
    return write_synthesis(build_grasp(params, **fields), path, fmt=fmt)
