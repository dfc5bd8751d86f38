"""BioTac forward model: parameters + contact inputs + seed -> raw sensor counts.

Pure functions, no files. The physics and its honest limits are described in docs/model.md.
Everything here is deterministic given the seed; parameters are rounded to 6 decimals when
they are sampled so that the truth file holds exactly the values the model used.

Per sample (100 Hz) the model computes, for one BioTac:

* temperature: first-order warm-up from ``start_c`` to ``end_c`` (time constant
  ``warmup_tau_s``) plus a first-order pull toward a touched object's temperature while in
  contact; tdc is the inverse of eq. 3.4 of it;
* electrodes: ``e_i = base_i + alpha_i * tdc`` (eq. 3.6) plus the contact response
  ``s_i * k * sat(F) * (-drop * w_i + bulge * (1 - w_i))`` with a Gaussian kernel ``w_i`` of the
  distance from the contact to electrode i on the skin, ``sat(F) = 1 - exp(-F / force_scale)``,
  press-to-press gain ``k``, passed through a two-time-constant lag (skin creep, hysteresis);
* pdc: ``base + coeff * tdc + gain(contact) * k_pdc * smin(F, F_sat)`` (linear to ~2 N, then
  flat), gain interpolated over the 19 electrode locations;
* tac: offset + gain * high-pass(tdc) (the thermal-flux channel follows tdc changes);
* pac (2 kHz, 20 samples per message): offset + gain * high-pass(pdc contact pressure) plus
  ringing bursts on making and breaking contact and sliding noise;
* white noise on every channel, rounding, clipping to 12 bits.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass, field, fields

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from biotac_calib.core.geometry import (
    ELECTRODE_SURFACE_MM,
    N_ELECTRODES,
    REGIONS,
    project_to_surface,
)
from biotac_calib.core.units import FULL_SCALE, celsius_to_tdc
from biotac_calib.ingest.recording import FINGERS

FloatArray = npt.NDArray[np.float64]
I16Array = npt.NDArray[np.int16]

MODEL_VERSION = "1"
"""Bumped whenever the same seed would give different output."""

N_PAC = 20
"""pac samples buffered per 100 Hz message (pac is sampled at 2 kHz)."""
PAC_RATE_HZ = 2000.0

UNPLUGGED_PDC = -9784
UNPLUGGED_TAC = 32518

MIRROR_PAIRS: tuple[tuple[int, int], ...] = (
    (1, 11), (2, 12), (3, 13), (4, 14), (5, 15), (6, 16), (8, 9),
)
"""Electrodes mirrored about the BioTac's x-z plane (1-based); 7, 10, 17, 18, 19 lie on it."""

_REGION_ALPHA = {
    "fingertip": 0.45,
    "fingertip_side": 0.36,
    "finger_side": 0.40,
    "centre_side": 0.18,
    "pad_centre": 0.12,
}
"""Mean temperature coefficient per region (counts per tdc count; thesis fig. 3.8: fingertip
and finger sides are the most temperature dependent)."""

_REGION_PDC_GAIN = {
    "pad_centre": 150.0,
    "centre_side": 125.0,
    "finger_side": 85.0,
    "fingertip": 70.0,
    "fingertip_side": 62.0,
}
"""Mean pdc counts per newton per region (thesis fig. 3.24/3.25: lower on the tip and sides)."""

_REGION_IDLE = {
    "fingertip": (3150.0, 3400.0),
    "fingertip_side": (2950.0, 3250.0),
    "finger_side": (3350.0, 3550.0),
    "centre_side": (3450.0, 3620.0),
    "pad_centre": (3450.0, 3620.0),
}
"""Range of idle electrode counts at the cold-start temperature (Penn BOLT recordings)."""


def _region_array(table: dict[str, float]) -> FloatArray:
    out = np.empty(N_ELECTRODES)
    for name, members in REGIONS.items():
        for e in members:
            out[e - 1] = table[name]
    return out


def _r6(x: npt.ArrayLike) -> FloatArray:
    return np.asarray(np.round(np.asarray(x, dtype=np.float64), 6) + 0.0)


@dataclass(frozen=True)
class ModelConstants:
    """Constants shared by all sensors (written to the truth file under ``model``)."""

    kernel_mm: float = 3.5
    """Gaussian width of the electrode drop around the contact (distance on the skin)."""
    drop_counts: float = 800.0
    """Electrode drop right under a saturated press (sensitivity 1)."""
    bulge_ring_counts: float = 250.0
    bulge_ring_mm: float = 6.0
    """Rise of the electrodes around a saturated press, largest ``bulge_ring_mm`` away (the skin
    bulges out around the dent): ``(d / r)^2 exp(1 - (d / r)^2)``."""
    bulge_counts: float = 30.0
    """Rise of every electrode away from a saturated press (fluid pushed there)."""
    force_scale_n: float = 1.5
    """Electrode response saturation: sat(F) = 1 - exp(-F / force_scale_n)."""
    lag_fast_s: float = 0.04
    lag_slow_s: float = 0.4
    creep_fraction: float = 0.2
    """Electrode response = (1 - c) lag(fast) + c lag(slow) of the instantaneous response."""
    pdc_saturation_n: float = 2.2
    pdc_knee_per_n: float = 8.0
    """pdc force term smin(F, F_sat) = -log(exp(-kF) + exp(-k F_sat)) / k."""
    pdc_kernel_mm: float = 2.5
    """Width of the Gaussian interpolation of the pdc gain between electrode locations."""
    pdc_lag_s: float = 0.01
    contact_threshold_n: float = 0.05
    """Force above which the skin touches (thermal contact, pac bursts)."""
    tac_gain: float = 98.0
    tac_highpass_hz: float = 0.45
    pac_gain: float = 99.1
    """pac counts per pdc count of dynamic pressure (36.5 Pa / 0.37 Pa with the 99.1 amplifier)."""
    pac_highpass_hz: float = 10.0
    burst_counts: float = 120.0
    burst_hz: float = 250.0
    burst_decay_s: float = 0.015
    slide_counts_per_n_mm_s: float = 6.0
    noise_electrode: float = 0.6
    noise_pdc: float = 0.45
    noise_tdc: float = 0.5
    noise_tac: float = 1.0
    noise_pac: float = 3.5

    def to_dict(self) -> dict[str, float]:
        """Field name -> value."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


DEFAULT_CONSTANTS = ModelConstants()


@dataclass(frozen=True)
class SensorParams:
    """Generating parameters of one BioTac.

    Attributes:
        sensor: Sensor id (``ff`` .. ``th``).
        electrode_base: Intercept of eq. 3.6, electrode counts at tdc 0 (19).
        alpha: Temperature coefficient of each electrode, counts per tdc count (19).
        sensitivity: Multiplier of each electrode's contact response (19).
        electrode_centre_mm: Sensitive centre of each electrode on the skin (19 x 3): the
            table position projected on the skin, moved by ~1 mm (skin thickness, fluid,
            manufacturing), so the nominal positions the estimators use are slightly off.
        pdc_base: Intercept of pdc at tdc 0.
        pdc_temp_coeff: pdc counts per tdc count.
        pdc_gain_nodes: Node values (counts/N) of the pdc gain field at the 19 electrode
            locations, before kernel interpolation (see ``pdc_gain_at``).
        tac_offset: tac counts at zero thermal flux.
        pac_offset: pac counts at zero dynamic pressure.
        start_c: Thermistor temperature at power-on.
        end_c: Equilibrium temperature of the heated sensor.
        warmup_tau_s: Warm-up time constant.
        unplugged: The finger reads as unplugged.
    """

    sensor: str
    electrode_base: FloatArray
    alpha: FloatArray
    sensitivity: FloatArray
    electrode_centre_mm: FloatArray
    pdc_base: float
    pdc_temp_coeff: float
    pdc_gain_nodes: FloatArray
    tac_offset: float
    pac_offset: float
    start_c: float
    end_c: float
    warmup_tau_s: float
    unplugged: bool = False

    def truth(self, constants: ModelConstants = DEFAULT_CONSTANTS) -> dict[str, object]:
        """The truth-file section of this sensor (plain Python types)."""
        d = asdict(self)
        out: dict[str, object] = {}
        for k, v in d.items():
            out[k] = v.tolist() if isinstance(v, np.ndarray) else v
        out.pop("sensor")
        out["pdc_gain_counts_per_n"] = pdc_gain_at(
            ELECTRODE_SURFACE_MM, self.pdc_gain_nodes, constants.pdc_kernel_mm
        ).tolist()
        out["tdc_start"] = float(celsius_to_tdc(self.start_c))
        out["tdc_end"] = float(celsius_to_tdc(self.end_c))
        return out


def sample_sensor(sensor: str, index: int, seed: int, *, unplugged: bool = False) -> SensorParams:
    """Draw one BioTac's parameters; stream ``[seed, 1, index]`` so fingers are independent.

    Args:
        sensor: Sensor id.
        index: Finger index (0..4), selects the random stream.
        seed: Hand seed.
        unplugged: Mark the finger unplugged (parameters are still drawn).
    """
    rng = np.random.default_rng([seed, 1, index])
    start_c = 34.0 + 0.3 * rng.standard_normal()
    end_c = 45.0 + 0.6 * rng.standard_normal()
    tau = rng.uniform(420.0, 660.0)
    # temperature coefficients: regional means, mirror-symmetric part, small asymmetry
    scale = np.exp(0.2 * rng.standard_normal())
    alpha = _region_array(_REGION_ALPHA) * scale
    sym = 0.05 * rng.standard_normal(N_ELECTRODES)
    for a, b in MIRROR_PAIRS:
        sym[b - 1] = sym[a - 1]
    alpha = alpha + sym + 0.015 * rng.standard_normal(N_ELECTRODES)
    sensitivity = np.exp(0.3 * rng.standard_normal(N_ELECTRODES))
    centres = project_to_surface(ELECTRODE_SURFACE_MM + 1.5 * rng.standard_normal((N_ELECTRODES, 3)))
    lo = np.empty(N_ELECTRODES)
    hi = np.empty(N_ELECTRODES)
    for name, members in REGIONS.items():
        for e in members:
            lo[e - 1], hi[e - 1] = _REGION_IDLE[name]
    idle_cold = rng.uniform(lo, hi)
    tdc0 = float(celsius_to_tdc(start_c))
    base = idle_cold - alpha * tdc0
    pdc_idle = rng.uniform(800.0, 2400.0)
    pdc_coeff = 0.03 * rng.standard_normal()
    gain_nodes = (_region_array(_REGION_PDC_GAIN) * np.exp(0.15 * rng.standard_normal())
                  * np.exp(0.05 * rng.standard_normal(N_ELECTRODES)))
    tac_offset = rng.uniform(1990.0, 2080.0)
    pac_offset = rng.uniform(1980.0, 2100.0)
    return SensorParams(
        sensor=sensor,
        electrode_base=_r6(base),
        alpha=_r6(alpha),
        sensitivity=_r6(sensitivity),
        electrode_centre_mm=_r6(centres),
        pdc_base=float(_r6(pdc_idle - pdc_coeff * tdc0)),
        pdc_temp_coeff=float(_r6(pdc_coeff)),
        pdc_gain_nodes=_r6(gain_nodes),
        tac_offset=float(_r6(tac_offset)),
        pac_offset=float(_r6(pac_offset)),
        start_c=float(_r6(start_c)),
        end_c=float(_r6(end_c)),
        warmup_tau_s=float(_r6(tau)),
        unplugged=unplugged,
    )


def sample_hand(
    seed: int, *, sensors: tuple[str, ...] = FINGERS,
    unplugged: tuple[str, ...] = (),
) -> dict[str, SensorParams]:
    """Parameters of every sensor of a hand (same seed, same hand, in every scenario)."""
    return {
        s: sample_sensor(s, i, seed, unplugged=s in unplugged) for i, s in enumerate(sensors)
    }


# ---------------------------------------------------------------------------------------------
# Inputs and outputs


@dataclass(frozen=True)
class ContactTrack:
    """What touches one sensor, per tactile sample.

    Attributes:
        force_n: Normal force, N (n).
        point_mm: Contact point on the skin, BioTac frame, mm (n x 3; ignored where the force
            is zero).
        press_gain: Multiplier of the electrode response of the current press (n).
        pdc_press_gain: Multiplier of the pdc response of the current press (n).
        slide_mm_s: Sliding speed of the contact (n), drives pac noise.
        object_c: Temperature of the touched object (n).
        coupling_per_s: Thermal coupling rate toward ``object_c`` while in contact (n);
            must be piecewise constant for the exact temperature solution.
    """

    force_n: FloatArray
    point_mm: FloatArray
    press_gain: FloatArray
    pdc_press_gain: FloatArray
    slide_mm_s: FloatArray
    object_c: FloatArray
    coupling_per_s: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = self.force_n.shape[0]
        if self.coupling_per_s.shape[0] == 0:
            object.__setattr__(self, "coupling_per_s", np.zeros(n))
        for name in ("point_mm", "press_gain", "pdc_press_gain", "slide_mm_s", "object_c",
                     "coupling_per_s"):
            if getattr(self, name).shape[0] != n:
                raise ValueError(f"ContactTrack.{name} has {getattr(self, name).shape[0]} rows, "
                                 f"force_n has {n}")

    @classmethod
    def idle(cls, n: int) -> ContactTrack:
        """No contact for ``n`` samples."""
        z = np.zeros(n)
        return cls(force_n=z, point_mm=np.zeros((n, 3)), press_gain=np.ones(n),
                   pdc_press_gain=np.ones(n), slide_mm_s=z, object_c=np.full(n, 25.0),
                   coupling_per_s=z)


@dataclass(frozen=True)
class SensorCounts:
    """Raw counts of one sensor, as a BiotacAll entry carries them, plus the true temperature.

    Attributes:
        electrodes: n x 19 int16.
        pdc, tdc, tac: n int16.
        pac: n x 20 int16, the 2 kHz samples buffered since the previous message, oldest first.
        pac0, pac1: The two most recent pac samples (``pac[:, -2]``, ``pac[:, -1]``).
        celsius: True thermistor temperature (float), n.
        tdc_true: True tdc before noise and rounding (float), n.
    """

    electrodes: I16Array
    pdc: I16Array
    tdc: I16Array
    tac: I16Array
    pac: I16Array
    pac0: I16Array
    pac1: I16Array
    celsius: FloatArray
    tdc_true: FloatArray

    def __len__(self) -> int:
        return int(self.pdc.shape[0])


# ---------------------------------------------------------------------------------------------
# Model pieces (vectorized)


def electrode_saturation(force_n: npt.ArrayLike, constants: ModelConstants = DEFAULT_CONSTANTS
                         ) -> FloatArray:
    """sat(F) = 1 - exp(-F / force_scale) for F >= 0."""
    f = np.maximum(np.asarray(force_n, dtype=np.float64), 0.0)
    return -np.expm1(-f / constants.force_scale_n)


def pdc_force_term(force_n: npt.ArrayLike, constants: ModelConstants = DEFAULT_CONSTANTS
                   ) -> FloatArray:
    """smin(F, F_sat): ~F below 2 N, flat at F_sat above (smooth minimum, sharpness k)."""
    f = np.maximum(np.asarray(force_n, dtype=np.float64), 0.0)
    k = constants.pdc_knee_per_n
    return -np.logaddexp(-k * f, -k * constants.pdc_saturation_n) / k + (
        np.log1p(np.exp(-k * constants.pdc_saturation_n)) / k
    )


def pdc_gain_at(points_mm: npt.ArrayLike, nodes: npt.ArrayLike, kernel_mm: float) -> FloatArray:
    """pdc counts per newton at skin points: Gaussian-kernel mean of the 19 node values."""
    p = np.atleast_2d(np.asarray(points_mm, dtype=np.float64))
    d2 = np.sum((p[:, None, :] - ELECTRODE_SURFACE_MM[None, :, :]) ** 2, axis=-1)
    logw = -d2 / (2.0 * kernel_mm**2)
    logw -= logw.max(axis=1, keepdims=True)
    w = np.exp(logw)
    return np.asarray(w @ np.asarray(nodes, dtype=np.float64) / w.sum(axis=1))


def electrode_pattern(
    points_mm: npt.ArrayLike, centres_mm: npt.ArrayLike | None = None,
    constants: ModelConstants = DEFAULT_CONSTANTS,
) -> FloatArray:
    """Per-electrode response to a saturated press (sensitivity 1) at each point.

    ``-drop w + (bulge + ring_bulge ring) (1 - w)`` with ``w = exp(-d^2 / 2 kernel^2)`` and
    ``ring = (d / r)^2 exp(1 - (d / r)^2)``, d the distance from the point to each electrode's
    sensitive centre on the skin (``centres_mm``, default the table positions projected).
    """
    p = np.atleast_2d(np.asarray(points_mm, dtype=np.float64))
    ref = ELECTRODE_SURFACE_MM if centres_mm is None else np.asarray(centres_mm, np.float64)
    d2 = np.sum((p[:, None, :] - ref[None, :, :]) ** 2, axis=-1)
    c = constants
    w = np.exp(-d2 / (2.0 * c.kernel_mm**2))
    q = d2 / c.bulge_ring_mm**2
    ring = q * np.exp(1.0 - q)
    return np.asarray(-c.drop_counts * w + (c.bulge_counts + c.bulge_ring_counts * ring) * (1.0 - w))


def _lag(x: FloatArray, dt: float, tau: float) -> FloatArray:
    """First-order low-pass along axis 0 (exact for piecewise-constant input), y_0 = x_0 a."""
    if tau <= 0:
        return x
    a = float(np.exp(-dt / tau))
    return np.asarray(lfilter([1.0 - a], [1.0, -a], x, axis=0))


def _highpass(x: FloatArray, dt: float, cutoff_hz: float) -> FloatArray:
    """First-order high-pass, y_n = b (y_{n-1} + x_n - x_{n-1}), starting at rest on x_0."""
    tau = 1.0 / (2.0 * np.pi * cutoff_hz)
    b = tau / (tau + dt)
    y = lfilter([b, -b], [1.0, -b], x - x[0], axis=0)
    return np.asarray(y)


def temperature_celsius(
    params: SensorParams, t_s: FloatArray, contact: ContactTrack | None = None,
    constants: ModelConstants = DEFAULT_CONSTANTS,
) -> FloatArray:
    """Thermistor temperature at times ``t_s`` (seconds since power-on).

    dT/dt = (end - T) / tau_warm + c(t) (T_object - T), with c the contact coupling while the
    force exceeds the contact threshold, solved exactly on each piece of constant inputs; the
    inputs of sample j hold over (t_{j-1}, t_j].
    """
    t = np.asarray(t_s, dtype=np.float64)
    a_h = 1.0 / params.warmup_tau_s
    if contact is None or not np.any(contact.force_n > constants.contact_threshold_n):
        return params.end_c + (params.start_c - params.end_c) * np.exp(-a_h * t)
    on = contact.force_n > constants.contact_threshold_n
    a_c = np.where(on, contact.coupling_per_s, 0.0)
    a = a_h + a_c
    teq = (a_h * params.end_c + a_c * contact.object_c) / a
    change = np.flatnonzero((np.diff(a) != 0) | (np.diff(teq) != 0)) + 1
    bounds = np.concatenate([[0], change, [t.shape[0]]])
    out = np.empty_like(t)
    # state at the start of the first piece: warm-up from power-on
    temp = params.end_c + (params.start_c - params.end_c) * np.exp(-a_h * t[0])
    t_prev = t[0]
    for s, e in itertools.pairwise(bounds.tolist()):
        # carry the previous piece's solution to this piece's first sample
        out[s:e] = teq[s] + (temp - teq[s]) * np.exp(-a[s] * (t[s:e] - t_prev))
        temp = float(out[e - 1])
        t_prev = float(t[e - 1])
    return out


def simulate_sensor(
    params: SensorParams,
    t_s: npt.ArrayLike,
    contact: ContactTrack | None = None,
    *,
    seed: int | list[int] | tuple[int, ...],
    constants: ModelConstants = DEFAULT_CONSTANTS,
) -> SensorCounts:
    """Raw counts of one BioTac at tactile sample times ``t_s`` (seconds since power-on).

    Args:
        params: The sensor's parameters.
        t_s: Uniformly spaced sample times (the period is taken from the first two).
        contact: What touches the sensor, or None for idle.
        seed: Noise seed (anything ``numpy.random.default_rng`` takes).
        constants: Model constants.

    Returns:
        The counts; deterministic for a given seed.
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = t.shape[0]
    if params.unplugged:
        return unplugged_counts(n)
    dt = float(t[1] - t[0]) if n > 1 else 0.01
    c = constants
    rng = np.random.default_rng(seed)

    celsius = temperature_celsius(params, t, contact, c)
    tdc_true = celsius_to_tdc(celsius)

    electrodes = params.electrode_base[None, :] + params.alpha[None, :] * tdc_true[:, None]
    pdc = params.pdc_base + params.pdc_temp_coeff * tdc_true
    pdc_contact = np.zeros(n)
    touching = np.zeros(n, dtype=bool)
    if contact is not None:
        m = contact.force_n > 0
        touching = contact.force_n > c.contact_threshold_n
        if np.any(m):
            inst = np.zeros((n, N_ELECTRODES))
            sat = electrode_saturation(contact.force_n[m], c) * contact.press_gain[m]
            inst[m] = (electrode_pattern(contact.point_mm[m], params.electrode_centre_mm, c)
                       * params.sensitivity[None, :]
                       * sat[:, None])
            resp = ((1.0 - c.creep_fraction) * _lag(inst, dt, c.lag_fast_s)
                    + c.creep_fraction * _lag(inst, dt, c.lag_slow_s))
            electrodes = electrodes + resp
            inst_p = np.zeros(n)
            inst_p[m] = (pdc_gain_at(contact.point_mm[m], params.pdc_gain_nodes, c.pdc_kernel_mm)
                         * contact.pdc_press_gain[m] * pdc_force_term(contact.force_n[m], c))
            pdc_contact = _lag(inst_p, dt, c.pdc_lag_s)
            pdc = pdc + pdc_contact

    tac = params.tac_offset + c.tac_gain * _highpass(tdc_true, dt, c.tac_highpass_hz)

    # pac at 2 kHz: the 20 samples of message k span (t_k - 10 ms, t_k]
    sub = N_PAC
    t_pac = (t[:, None] + dt * (np.arange(1, sub + 1)[None, :] - sub) / sub).ravel()
    dt_pac = dt / sub
    pac = np.full(t_pac.shape[0], params.pac_offset)
    if contact is not None and np.any(pdc_contact != 0):
        p2k = np.interp(t_pac, t, pdc_contact)
        pac += c.pac_gain * _highpass(p2k, dt_pac, c.pac_highpass_hz)

    # noise: always drawn in the same order so a seed means the same noise
    electrodes = electrodes + c.noise_electrode * rng.standard_normal((n, N_ELECTRODES))
    pdc = pdc + c.noise_pdc * rng.standard_normal(n)
    tdc = tdc_true + c.noise_tdc * rng.standard_normal(n)
    tac = tac + c.noise_tac * rng.standard_normal(n)
    pac += c.noise_pac * rng.standard_normal(pac.shape[0])

    if contact is not None:
        # ringing bursts where contact is made or broken
        edges = np.flatnonzero(np.diff(touching.astype(np.int8)) != 0) + 1
        if edges.size:
            amps = c.burst_counts * np.exp(0.4 * rng.standard_normal(edges.size))
            signs = np.where(rng.random(edges.size) < 0.5, -1.0, 1.0)
            freqs = c.burst_hz * np.exp(0.2 * rng.standard_normal(edges.size))
            width = int(np.ceil(6 * c.burst_decay_s / dt_pac))
            tau_rel = np.arange(width) * dt_pac
            for k, edge in enumerate(edges.tolist()):
                start = int(edge) * sub + sub // 2
                stop = min(start + width, pac.shape[0])
                tt = tau_rel[: stop - start]
                pac[start:stop] += (signs[k] * amps[k] * np.exp(-tt / c.burst_decay_s)
                                    * np.sin(2 * np.pi * freqs[k] * tt))
        slide = contact.slide_mm_s * np.maximum(contact.force_n, 0.0)
        if np.any(slide > 0):
            std = np.repeat(c.slide_counts_per_n_mm_s * slide, sub)
            pac += std * rng.standard_normal(pac.shape[0])

    pac_i = _quantize(pac).reshape(n, sub)
    return SensorCounts(
        electrodes=_quantize(electrodes),
        pdc=_quantize(pdc),
        tdc=_quantize(tdc),
        tac=_quantize(tac),
        pac=pac_i,
        pac0=pac_i[:, -2].copy(),
        pac1=pac_i[:, -1].copy(),
        celsius=celsius,
        tdc_true=tdc_true,
    )


def _quantize(x: FloatArray) -> I16Array:
    return np.clip(np.rint(x), 0.0, FULL_SCALE).astype(np.int16)


def unplugged_counts(n: int) -> SensorCounts:
    """What an unplugged finger reports: pdc -9784, tac 32518, zero electrodes, tdc and pac."""
    z = np.zeros(n, np.int16)
    return SensorCounts(
        electrodes=np.zeros((n, N_ELECTRODES), np.int16),
        pdc=np.full(n, UNPLUGGED_PDC, np.int16),
        tdc=z.copy(),
        tac=np.full(n, UNPLUGGED_TAC, np.int16),
        pac=np.zeros((n, N_PAC), np.int16),
        pac0=z.copy(),
        pac1=z.copy(),
        celsius=np.full(n, np.nan),
        tdc_true=np.full(n, np.nan),
    )
