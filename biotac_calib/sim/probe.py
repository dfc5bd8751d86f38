"""The probe scenario: the thesis' ground-truth session with a camera, tags and an F/T sensor.

Conventions: ``T_a_b`` is the pose of frame b in frame a (maps b coordinates to a), metres,
quaternions x y z w. Times in the truth file: ``*_rel_ns`` since the recording start,
``*_t_ns`` absolute (header-stamp clock).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from biotac_calib.core.errors import OptionError
from biotac_calib.core.geometry import nearest_electrodes, surface_normals
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim.common import (
    MAX_ON_BEFORE_S,
    PROBE_COUPLING_PER_S,
    ROOM_C,
    ScenarioParams,
    base_truth,
    check_count,
    check_number,
    electrode_cycle,
    pose,
    press_force,
    resolve_params,
    scenario_rng,
    simulate_hand,
    surface_points_near,
)
from biotac_calib.sim.model import ContactTrack, sample_hand
from biotac_calib.sim.synth_recording import (
    CAMERA_FRAME,
    DEFAULT_RIG,
    FT_FRAME,
    START_T_NS,
    TAG_TOPIC,
    WRENCH_TOPIC,
    FloatArray,
    IntArray,
    Synthesis,
    SynthResult,
    TagFrames,
    WrenchData,
    check_format,
    grid_ns,
    log_times,
    write_synthesis,
)

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

@dataclass(frozen=True, kw_only=True)
class ProbeParams(ScenarioParams):
    """Parameters of the probe session (and, inherited, ``seed`` and ``unplugged``).

    Attributes:
        presses: Number of presses, 1..5000.
        sensor: The probed finger (plugged).
        rate_hz: Tactile rate, in [1, 1000].
        wrench_rate_hz: F/T rate, in [1, 10000].
        tag_rate_hz: Camera rate, in [1, 1000].
        on_before_s: Seconds the sensors were powered before the recording (warm-up state).
        tag_noise_m: Tag position noise (std per camera axis; 3x along the optical axis).
        tag_noise_deg: Tag orientation noise (std per axis).
        tag_dropout: Probability that a tag is missed in a frame, in [0, 1).
        ft_noise_n: F/T force noise std (torque noise is 1/100 of it in N m).
        pdc_saturation_n: Force at which the sensor's pdc saturates (the forward model's
            ``pdc_saturation_n``): another BioTac's knee.
        pdc_knee_per_n: Sharpness of that saturation (``pdc_knee_per_n``: 50 is a hard knee,
            2 a soft one that bends half a newton before it).
    """

    presses: int = 200
    sensor: str = "ff"
    rate_hz: float = 100.0
    wrench_rate_hz: float = 250.0
    tag_rate_hz: float = 30.0
    on_before_s: float = 1800.0
    tag_noise_m: float = 0.0003
    tag_noise_deg: float = 0.3
    tag_dropout: float = 0.02
    ft_noise_n: float = 0.004
    pdc_saturation_n: float = 2.2
    pdc_knee_per_n: float = 8.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_count("presses", self.presses, 1, 5000)
        if self.sensor not in FINGERS or self.sensor in self.unplugged:
            raise OptionError("sensor", f"must be a plugged finger of {' '.join(FINGERS)}, "
                                        f"not {self.sensor!r}")
        check_number("rate_hz", self.rate_hz, 1, 1000, unit=" Hz")
        check_number("wrench_rate_hz", self.wrench_rate_hz, 1, 10000, unit=" Hz")
        check_number("tag_rate_hz", self.tag_rate_hz, 1, 1000, unit=" Hz")
        check_number("on_before_s", self.on_before_s, 0, MAX_ON_BEFORE_S, unit=" s")
        check_number("tag_noise_m", self.tag_noise_m, 0, 0.1, unit=" m")
        check_number("tag_noise_deg", self.tag_noise_deg, 0, 45, unit=" deg")
        check_number("tag_dropout", self.tag_dropout, 0, 1, high_open=True)
        check_number("ft_noise_n", self.ft_noise_n, 0, 10, unit=" N")
        check_number("pdc_saturation_n", self.pdc_saturation_n, 0.5, 10, unit=" N")
        check_number("pdc_knee_per_n", self.pdc_knee_per_n, 0.5, 200, unit=" per N")


@dataclass(frozen=True)
class ProbePlan:
    """The probe session's schedule and geometry (seconds since the recording start).

    Per press k: ``move0`` (BioTac starts moving to the new pose), ``move1`` (arrived,
    retracted by ``gap_m``), ``start`` (force starts), ``end`` (force back to 0), ``ret1``
    (retracted again). ``R_cam_biotac`` holds the BioTac orientation of every press.
    """

    electrode: IntArray
    contact_mm: FloatArray
    normal: FloatArray
    tangent: FloatArray
    tangential_fraction: FloatArray
    peak_n: FloatArray
    move0: FloatArray
    move1: FloatArray
    start: FloatArray
    rise: FloatArray
    hold: FloatArray
    fall: FloatArray
    end: FloatArray
    ret1: FloatArray
    duration_s: float
    press_gain: FloatArray
    pdc_press_gain: FloatArray
    roll_deg: FloatArray
    R_cam_biotac: Rotation
    R_cam_probetag: Rotation
    p_cam_probetag: FloatArray
    p_cam_tip: FloatArray
    gap_m: float
    indent_max_m: float
    indent_force_n: float
    tip_radius_m: float

    def force(self, t: FloatArray) -> tuple[FloatArray, IntArray]:
        """Normal force (N) and press index (-1 between presses) at ``t`` seconds."""
        return press_force(t, self.start, self.rise, self.hold, self.fall, self.peak_n)

    def indentation_m(self, force_n: FloatArray) -> FloatArray:
        """Skin indentation under the probe: max (1 - exp(-F / F_i))."""
        return np.asarray(self.indent_max_m * -np.expm1(-np.maximum(force_n, 0) / self.indent_force_n))

    def biotac_pose(self, t: FloatArray) -> tuple[Rotation, FloatArray]:
        """``T_cam_biotac`` at times ``t``: rotations and translations (n x 3, m)."""
        from scipy.spatial.transform import Slerp

        t = np.asarray(t, dtype=np.float64)
        n_press = self.start.shape[0]
        # rotation: constant R_k from move1[k] to move0[k+1], slerp during each move
        keys = np.concatenate([[min(0.0, float(t.min())) - 1.0],
                               np.column_stack([self.move0, self.move1]).ravel(),
                               [max(self.duration_s, float(t.max())) + 1.0]])
        idx = np.concatenate([[0], np.column_stack([np.r_[0, np.arange(n_press - 1)],
                                                    np.arange(n_press)]).ravel(),
                              [n_press - 1]])
        rot = Slerp(keys, self.R_cam_biotac[idx])(t)
        c_m = self.contact_mm * 1e-3
        origin_ret = self.p_cam_tip[None, :] - self.R_cam_biotac.apply(
            c_m + (self.tip_radius_m + self.gap_m) * self.normal)
        k = np.clip(np.searchsorted(self.move0, t, side="right") - 1, 0, n_press - 1)
        before = t < self.move0[0]
        force, _ = self.force(t)
        app = (t >= self.move1[k]) & (t < self.start[k])
        prs = (t >= self.start[k]) & (t < self.end[k])
        ret = (t >= self.end[k]) & (t < self.ret1[k])
        with np.errstate(invalid="ignore", divide="ignore"):
            s_app = np.clip((t - self.move1[k]) / (self.start[k] - self.move1[k]), 0, 1)
            s_ret = np.clip((t - self.end[k]) / (self.ret1[k] - self.end[k]), 0, 1)
        gap = np.full(t.shape[0], self.gap_m)
        gap = np.where(app, self.gap_m * (1 + np.cos(np.pi * s_app)) / 2, gap)
        gap = np.where(prs, -self.indentation_m(force), gap)
        gap = np.where(ret, self.gap_m * (1 - np.cos(np.pi * s_ret)) / 2, gap)
        rk = self.R_cam_biotac[k]
        origin = self.p_cam_tip[None, :] - rk.apply(
            c_m[k] + (self.tip_radius_m + gap)[:, None] * self.normal[k])
        moving = (t >= self.move0[k]) & (t < self.move1[k]) & ~before
        with np.errstate(invalid="ignore", divide="ignore"):
            s_mv = np.clip((t - self.move0[k]) / (self.move1[k] - self.move0[k]), 0, 1)
        s_mv = (1 - np.cos(np.pi * s_mv)) / 2
        prev = origin_ret[np.clip(k - 1, 0, None)]
        lerp = prev + s_mv[:, None] * (origin_ret[k] - prev)
        origin = np.where(moving[:, None], lerp, origin)
        origin = np.where(before[:, None], origin_ret[0], origin)
        return rot, origin


def _probe_plan(rng: np.random.Generator, presses: int, rig: dict[str, Any]) -> ProbePlan:
    from scipy.spatial.transform import Rotation

    electrode = electrode_cycle(presses, rng)
    contact = surface_points_near(electrode, rng, 2.5)
    normal = surface_normals(contact)
    # tangential force direction: random, perpendicular to the normal
    helper = np.where(np.abs(normal[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]]))
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(normal, e1)
    ang = rng.uniform(0, 2 * np.pi, presses)
    tangent = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    tangential_fraction = rng.uniform(0.0, 0.1, presses)
    peak = rng.uniform(0.3, 5.0, presses)
    t_move = rng.uniform(1.0, 1.8, presses)
    t_app = rng.uniform(0.4, 0.6, presses)
    rise = rng.uniform(0.3, 0.9, presses)
    hold = rng.uniform(0.2, 1.2, presses)
    fall = rng.uniform(0.3, 0.9, presses)
    t_ret = rng.uniform(0.3, 0.5, presses)
    press_gain = np.exp(0.15 * rng.standard_normal(presses))
    pdc_press_gain = np.exp(0.05 * rng.standard_normal(presses))
    roll = rng.uniform(-25.0, 25.0, presses)
    lead_in, lead_out = 5.0, 3.0
    span = t_move + t_app + rise + hold + fall + t_ret
    move0 = lead_in + np.concatenate([[0.0], np.cumsum(span)[:-1]])
    move1 = move0 + t_move
    start = move1 + t_app
    end = start + rise + hold + fall
    ret1 = end + t_ret
    duration = float(ret1[-1] + lead_out)

    # fixed probe under the camera, its axis (tag z) pointing up toward the camera
    R_cam_probetag = Rotation.from_euler("xyz", [188.0, -6.0, 20.0], degrees=True)
    p_cam_probetag = np.array([0.012, 0.025, 0.38])
    _, t_pt = pose(rig["T_probetag_tip"]["translation"], rig["T_probetag_tip"]["rotation_xyzw"])
    p_cam_tip = p_cam_probetag + R_cam_probetag.apply(t_pt)
    axis = R_cam_probetag.apply([0.0, 0.0, 1.0])  # tag -> tip, into the BioTac
    # BioTac orientation per press: outward normal onto -axis, rolled about it
    x_cam = np.array([1.0, 0.0, 0.0])
    h0 = x_cam - x_cam.dot(axis) * axis
    h0 /= np.linalg.norm(h0)
    h = Rotation.from_rotvec(np.radians(roll)[:, None] * axis[None, :]).apply(h0)
    ref = np.where(np.abs(normal[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 0, 1.0]]))
    u = ref - np.sum(ref * normal, axis=1, keepdims=True) * normal
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    src = np.stack([normal, u, np.cross(normal, u)], axis=2)  # columns
    minus_a = np.broadcast_to(-axis, normal.shape)
    dst = np.stack([minus_a, h, np.cross(minus_a, h)], axis=2)
    R_cam_biotac = Rotation.from_matrix(dst @ np.transpose(src, (0, 2, 1)))
    return ProbePlan(
        electrode=electrode, contact_mm=contact, normal=normal, tangent=tangent,
        tangential_fraction=tangential_fraction, peak_n=peak, move0=move0, move1=move1,
        start=start, rise=rise, hold=hold, fall=fall, end=end, ret1=ret1, duration_s=duration,
        press_gain=press_gain, pdc_press_gain=pdc_press_gain, roll_deg=roll,
        R_cam_biotac=R_cam_biotac, R_cam_probetag=R_cam_probetag,
        p_cam_probetag=p_cam_probetag, p_cam_tip=p_cam_tip, gap_m=0.015,
        indent_max_m=0.0018, indent_force_n=1.5, tip_radius_m=float(rig["probe_tip_radius"]),
    )


def build_probe(params: ProbeParams | None = None, **fields: Any) -> Synthesis:
    """The thesis' ground-truth session (chapter 3.3): a spherical probe tip on an ATI Nano17
    pressed normally onto one BioTac at many locations (all electrode regions) and forces
    (0.3-5 N), observed by a camera seeing the BioTac tag and the probe tag.

    The probe stays still under the camera; the BioTac (on the hand) moves from press to press.
    Poses satisfy ``inverse(T_cam_biotactag * T_biotactag_biotac) * T_cam_probetag * tip =
    contact + (tip_radius - indentation(F)) * normal`` (BioTac frame), which projects onto the
    skin exactly at the contact point. The wrench is the force the BioTac exerts on the probe
    (along the outward skin normal, plus a small tangential part) in the F/T frame, with the
    torque about the F/T origin, a constant bias and noise.

    Args:
        params: The parameters; default ``ProbeParams()``.
        **fields: ``ProbeParams`` fields that replace those of ``params``.
    """
    from scipy.spatial.transform import Rotation

    p = resolve_params(ProbeParams, params, fields)
    rig = DEFAULT_RIG
    plan = _probe_plan(scenario_rng(p.seed, "probe", 3), p.presses, rig)

    # tactile
    n = int(np.ceil(plan.duration_s * p.rate_hz))
    t_rel = np.arange(n) / p.rate_hz
    force, k = plan.force(t_rel)
    kk = np.clip(k, 0, None)
    track = ContactTrack(
        force_n=force, point_mm=plan.contact_mm[kk], press_gain=plan.press_gain[kk],
        pdc_press_gain=plan.pdc_press_gain[kk], slide_mm_s=np.zeros(n),
        object_c=np.full(n, ROOM_C), coupling_per_s=np.full(n, PROBE_COUPLING_PER_S))
    hand = sample_hand(p.seed, unplugged=tuple(p.unplugged))
    from dataclasses import replace

    from biotac_calib.sim.model import DEFAULT_CONSTANTS

    constants = replace(DEFAULT_CONSTANTS, pdc_saturation_n=p.pdc_saturation_n,
                        pdc_knee_per_n=p.pdc_knee_per_n)
    counts = simulate_hand(hand, p.on_before_s + t_rel, {p.sensor: track}, p.seed, "probe",
                           constants=constants)
    stamps = grid_ns(n, p.rate_hz)
    log = log_times(stamps, scenario_rng(p.seed, "probe", 4), 0.0015, 0.0003)

    # wrench in the F/T frame
    nw = int(np.ceil(plan.duration_s * p.wrench_rate_hz))
    tw = 0.001 + np.arange(nw) / p.wrench_rate_hz
    fw, kw = plan.force(tw)
    kwc = np.clip(kw, 0, None)
    f_bt = fw[:, None] * (plan.normal[kwc] + plan.tangential_fraction[kwc, None] * plan.tangent[kwc])
    f_cam = plan.R_cam_biotac[kwc].apply(f_bt)
    R_pf, t_pf = pose(rig["T_probetag_ft"]["translation"], rig["T_probetag_ft"]["rotation_xyzw"])
    R_cam_ft = plan.R_cam_probetag * R_pf
    p_cam_ft = plan.p_cam_probetag + plan.R_cam_probetag.apply(t_pf)
    axis = plan.R_cam_probetag.apply([0.0, 0.0, 1.0])
    interface_cam = plan.p_cam_tip + plan.tip_radius_m * axis
    r_ft = R_cam_ft.inv().apply(interface_cam - p_cam_ft)
    f_ft = R_cam_ft.inv().apply(f_cam)
    tq_ft = np.cross(np.broadcast_to(r_ft, f_ft.shape), f_ft)
    rng_w = scenario_rng(p.seed, "probe", 6)
    bias_f = np.round(0.015 * rng_w.standard_normal(3), 6)
    bias_t = np.round(0.0002 * rng_w.standard_normal(3), 6)
    f_meas = f_ft + bias_f + p.ft_noise_n * rng_w.standard_normal((nw, 3))
    t_meas = tq_ft + bias_t + p.ft_noise_n * 0.01 * rng_w.standard_normal((nw, 3))
    w_stamps = START_T_NS + np.rint(tw * 1e9).astype(np.int64)
    w_log = log_times(w_stamps, rng_w, 0.003, 0.0005)
    wrench = WrenchData(w_stamps, w_log, f_meas, t_meas)

    # tag detections in the camera frame
    nt = int(np.ceil(plan.duration_s * p.tag_rate_hz))
    tt = 0.005 + np.arange(nt) / p.tag_rate_hz
    rot_bt, o_bt = plan.biotac_pose(tt)
    R_tb, t_tb = pose(rig["T_biotactag_biotac"]["translation"],
                      rig["T_biotactag_biotac"]["rotation_xyzw"])
    R_bt_tag = R_tb.inv()
    t_bt_tag = -R_bt_tag.apply(t_tb)
    R_cam_bttag = rot_bt * R_bt_tag
    p_cam_bttag = o_bt + rot_bt.apply(t_bt_tag)
    rng_t = scenario_rng(p.seed, "probe", 5)
    ids = (int(rig["biotac_tag_id"]), int(rig["probe_tag_id"]))
    pos = np.stack([p_cam_bttag, np.broadcast_to(plan.p_cam_probetag, (nt, 3))], axis=1)
    quat = np.stack([R_cam_bttag.as_quat(), np.broadcast_to(plan.R_cam_probetag.as_quat(), (nt, 4))],
                    axis=1)
    sigma = p.tag_noise_m * np.array([1.0, 1.0, 3.0])
    pos = pos + sigma * rng_t.standard_normal((nt, 2, 3))
    noise_rot = Rotation.from_rotvec(np.radians(p.tag_noise_deg)
                                     * rng_t.standard_normal((nt * 2, 3)))
    quat = (noise_rot * Rotation.from_quat(quat.reshape(-1, 4))).as_quat(canonical=True)
    quat = quat.reshape(nt, 2, 4)
    seen = rng_t.random((nt, 2)) >= p.tag_dropout
    t_stamps = START_T_NS + np.rint(tt * 1e9).astype(np.int64)
    t_log = log_times(t_stamps, rng_t, 0.040, 0.003)
    frames = TagFrames(t_stamps, t_log, ids, seen, pos, quat, 0.015)

    truth = base_truth("probe", p.seed, hand, n, p.rate_hz, p.on_before_s, constants=constants)
    near = nearest_electrodes(plan.contact_mm)[0][:, 0] + 1
    zero_tip = plan.contact_mm + plan.tip_radius_m * 1e3 * plan.normal
    presses_truth = []
    for i in range(p.presses):
        s_ns = int(np.rint(plan.start[i] * 1e9))
        e_ns = int(np.rint(plan.end[i] * 1e9))
        presses_truth.append({
            "index": i, "sensor": p.sensor,
            "start_rel_ns": s_ns, "end_rel_ns": e_ns,
            "start_t_ns": START_T_NS + s_ns, "end_t_ns": START_T_NS + e_ns,
            "rise_s": plan.rise[i], "hold_s": plan.hold[i], "fall_s": plan.fall[i],
            "contact_mm": plan.contact_mm[i], "normal": plan.normal[i],
            "tip_centre_mm": zero_tip[i],
            "force_peak_n": plan.peak_n[i],
            "indentation_peak_mm": float(plan.indentation_m(plan.peak_n[i : i + 1])[0] * 1e3),
            "nearest_electrode": int(near[i]), "target_electrode": int(plan.electrode[i] + 1),
            "press_gain": plan.press_gain[i], "pdc_press_gain": plan.pdc_press_gain[i],
            "tangential_fraction": plan.tangential_fraction[i], "tangent": plan.tangent[i],
            "roll_deg": plan.roll_deg[i],
        })
    truth["presses"] = presses_truth
    truth["probed_sensor"] = p.sensor
    truth["press_shape"] = ("raised cosine: rise over rise_s from start_t_ns, hold force_peak_n "
                            "for hold_s, fall over fall_s to end_t_ns")
    truth["probe"] = {
        "object_c": ROOM_C, "thermal_coupling_per_s": PROBE_COUPLING_PER_S,
        "indentation_max_mm": plan.indent_max_m * 1e3, "indentation_force_n": plan.indent_force_n,
        "retract_gap_mm": plan.gap_m * 1e3,
        "T_cam_probetag": {"translation": plan.p_cam_probetag,
                           "rotation_xyzw": plan.R_cam_probetag.as_quat(canonical=True)},
    }
    truth["wrench"] = {
        "topic": WRENCH_TOPIC, "frame_id": FT_FRAME, "rate_hz": p.wrench_rate_hz,
        "messages": nw, "bias_force_n": bias_f, "bias_torque_nm": bias_t,
        "noise_force_n": p.ft_noise_n, "noise_torque_nm": p.ft_noise_n * 0.01,
        "meaning": "force the BioTac exerts on the probe, F/T frame; torque about the F/T origin",
    }
    truth["tags"] = {
        "topic": TAG_TOPIC, "frame_id": CAMERA_FRAME, "rate_hz": p.tag_rate_hz, "messages": nt,
        "ids": list(ids), "size_m": 0.015, "noise_m": p.tag_noise_m,
        "noise_optical_axis_factor": 3.0, "noise_deg": p.tag_noise_deg, "dropout": p.tag_dropout,
        "detections": {str(ids[0]): int(seen[:, 0].sum()), str(ids[1]): int(seen[:, 1].sum())},
    }
    return Synthesis("probe", stamps, log, counts, truth, rig, contacts={p.sensor: track},
                     wrench=wrench, tags=frames, plan=plan)


def probe(path: Path | str, *, fmt: str = "bag", params: ProbeParams | None = None,
          **fields: Any) -> SynthResult:
    """Write the probe session at ``path`` (format ``fmt``), then its rig and truth files.

    Args:
        path: Recording to write (``.bag`` / ``.mcap``).
        fmt: Container, see ``biotac_calib.ingest.recording_writer.FORMATS``.
        params: The parameters; default ``ProbeParams()``.
        **fields: ``ProbeParams`` fields (``seed``, ``presses``, ``sensor``, rates, noise, ...)
            replacing those of ``params``.
    """
    check_format(fmt)
    return write_synthesis(build_probe(params, **fields), path, fmt=fmt)
