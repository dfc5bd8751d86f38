"""The BioTac forward model of ``sim.model.simulate_sensor``, one 100 Hz sample at a time.

A closed-loop simulation decides the contact force as it goes, so the whole force track is
not known when a sample is due. ``SensorStepper`` keeps the model's state between samples
(temperature piece, the two skin-creep lags, the pdc lag, the tac and pac high-passes) and
computes each sample from the current contact alone.

Same model, same numbers: with the noise off (every ``noise_*`` constant 0) a stepped run gives
the counts ``simulate_sensor`` gives over the whole track. The floats differ by rounding only:
the stepper sums each channel in one matrix product, takes its time as ``t0_s + j dt_s`` and
its lag coefficients from ``dt_s`` (the batch takes the period from ``t[1] - t[0]``, which
carries the rounding of t), uses ``math.exp`` and ``d^2 = |r|^2 - 2 r.p + |p|^2``. Measured
(tests/sim/test_sensor_stream.py): electrodes within 2.5e-9 counts an hour after power-on
(1e-10 within minutes), pdc 1.4e-10, tdc 5e-12, tac 5e-10, pac 8e-8; so a count differs, by
1, only where the value lies that close to a rounding boundary.

What is not the batch model:

* noise: the same Gaussian laws (std per channel, white), drawn in blocks of ``NOISE_BLOCK``
  samples from the stepper's own stream; a seed gives the same run, not the batch's noise;
* pac: the deterministic part is the batch's (20 samples of the 10 Hz high-pass of the
  linearly interpolated pdc contact term); the ringing bursts at making and breaking contact
  and the sliding noise follow the batch's laws (amplitude, sign, frequency and decay; std
  ``6 F v``) with their own draws;
* the temperature of a run without contact is solved as one piece from ``t0_s`` where the batch
  uses the closed form from power-on (equal up to rounding);
* a stepper starts at rest at ``t0_s``, as a batch run does at its first sample: the skin lags
  are empty and the tac and pac high-passes start at rest on the first sample.

Speed: one sample is one matrix product for every channel, then the noise, the rounding and
the clipping (~10 numpy calls); a press adds 3 for the lags, and a contact point that moved 5
more for its pattern (a held point keeps its pattern).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, N_ELECTRODES
from biotac_calib.core.units import FULL_SCALE
from biotac_calib.sim.model import (
    DEFAULT_CONSTANTS,
    N_PAC,
    UNPLUGGED_PDC,
    UNPLUGGED_TAC,
    ModelConstants,
    SensorParams,
)

FloatArray = npt.NDArray[np.float64]
I16Array = npt.NDArray[np.int16]

NOISE_BLOCK = 512
"""Samples of noise drawn at once (one generator call per 5 s at 100 Hz)."""

_N = N_ELECTRODES
_N2 = 2 * N_ELECTRODES
# The sample buffer: electrodes, pdc, tdc, tac, pac (noised and quantized in one go).
_E = slice(0, _N)
_SCALARS = slice(_N, _N + 3)
_PAC = slice(_N + 3, _N + 3 + N_PAC)
_WIDTH = _N + 3 + N_PAC
# The product's inputs: buffer = _matrix @ _inputs.
_IN_TDC, _IN_ONE, _IN_PDC, _IN_TAC, _IN_PAC_Y, _IN_PAC_D = range(6)
_IN_LAGS = slice(6, 6 + _N2)  # the fast lag's 19 values, then the slow lag's
_TDC_NUMERATOR = FULL_SCALE * 155183.0  # units.celsius_to_tdc


class SensorSample(NamedTuple):
    """One 100 Hz sample of a BioTac, as ``simulate_sensor`` gives each row.

    Attributes:
        electrodes: 19 counts (int16).
        pdc, tdc, tac: Counts.
        pac: The 20 pac counts (2 kHz) since the previous sample, oldest first (int16).
        celsius: True thermistor temperature.
        tdc_true: True tdc before noise and rounding.
    """

    electrodes: I16Array
    pdc: int
    tdc: int
    tac: int
    pac: I16Array
    celsius: float
    tdc_true: float


class SensorStepper:
    """``simulate_sensor`` stepped: the counts of one sample from the current contact.

    Args:
        params: The sensor's parameters.
        seed: Noise seed (an int or a sequence of ints, as ``numpy.random.SeedSequence``).
        t0_s: Seconds since power-on of the first sample.
        dt_s: Sample period (0.01 s: 100 Hz).
        constants: Model constants.
    """

    def __init__(self, params: SensorParams, *, seed: int | Sequence[int], t0_s: float,
                 dt_s: float = 0.01, constants: ModelConstants = DEFAULT_CONSTANTS) -> None:
        if not (math.isfinite(t0_s) and t0_s >= 0):
            raise ValueError(f"t0_s must be finite and >= 0, not {t0_s!r}")
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be finite and > 0, not {dt_s!r}")
        c = constants
        self.params = params
        self.constants = c
        self.t0_s = float(t0_s)
        self.dt_s = dt = float(dt_s)
        self._j = 0
        noise_seq, event_seq = np.random.SeedSequence(seed).spawn(2)
        self._noise_rng = np.random.default_rng(noise_seq)
        self._event_rng = np.random.default_rng(event_seq)  # bursts, sliding: drawn on events
        self._noise_std = np.concatenate([np.full(_N, c.noise_electrode),
                                          [c.noise_pdc, c.noise_tdc, c.noise_tac],
                                          np.full(N_PAC, c.noise_pac)])
        self._noise = np.empty((NOISE_BLOCK, _WIDTH))
        self._noise_at = NOISE_BLOCK  # drawn at the first sample
        self._unplugged = params.unplugged
        self._threshold = c.contact_threshold_n

        # temperature (model.temperature_celsius): the current piece of constant input
        self._a_h = 1.0 / params.warmup_tau_s
        self._a_h_end = self._a_h * params.end_c
        self._piece = (math.nan, math.nan, 0.0, 0.0)  # rate, equilibrium, start value, start t
        self._temp = 0.0
        self._t_prev = 0.0

        # every channel is one product: buffer = _matrix @ _inputs with inputs (tdc, 1, pdc
        # contact term, tac high-pass, pac high-pass state, pac increment, the 38 lag values)
        m = np.zeros((_WIDTH, 6 + _N2))
        m[_E, _IN_TDC] = params.alpha
        m[_E, _IN_ONE] = params.electrode_base
        m[_E, _IN_LAGS] = np.hstack([(1.0 - c.creep_fraction) * np.eye(_N),
                                     c.creep_fraction * np.eye(_N)])
        m[_N, [_IN_TDC, _IN_ONE, _IN_PDC]] = params.pdc_temp_coeff, params.pdc_base, 1.0
        m[_N + 1, _IN_TDC] = 1.0
        m[_N + 2, [_IN_ONE, _IN_TAC]] = params.tac_offset, c.tac_gain
        # pac: 10 Hz high-pass at 2 kHz of the pdc contact term, linear between samples; over
        # one message of constant increment d per pac sample, y_j = b^j y_0 + d b (1 - b^j) / (1 - b)
        dt_pac = dt / N_PAC
        tau_p = 1.0 / (2.0 * np.pi * c.pac_highpass_hz)
        b = tau_p / (tau_p + dt_pac)
        bj = b ** np.arange(1, N_PAC + 1)
        ramp = b * (1.0 - bj) / (1.0 - b)
        m[_PAC, _IN_ONE] = params.pac_offset
        m[_PAC, _IN_PAC_Y] = c.pac_gain * bj
        m[_PAC, _IN_PAC_D] = c.pac_gain * ramp
        self._matrix = m
        self._inputs = np.zeros(6 + _N2)
        self._inputs[_IN_ONE] = 1.0
        self._lags = self._inputs[_IN_LAGS]
        self._pac_bn, self._pac_dn = float(bj[-1]), float(ramp[-1])
        self._pac_y = 0.0
        self._pdc_prev = 0.0

        # lags (model._lag, exact for piecewise-constant input)
        a_fast, b_fast = _lag_coefficients(dt, c.lag_fast_s)
        a_slow, b_slow = _lag_coefficients(dt, c.lag_slow_s)
        self._lag_a = np.repeat([a_fast, a_slow], _N)
        self._lag_in = np.zeros(_N2)
        self._lagging = False  # the lags hold something (else they stay exactly 0)
        self._a_pdc, self._b_pdc = _lag_coefficients(dt, c.pdc_lag_s)
        self._pdc_lag = 0.0
        self._force_scale = c.force_scale_n

        # the response pattern at a contact point (model.electrode_pattern, pdc_gain_at), per
        # lag (each of the 19 electrodes twice): with w = exp(-d^2 / 2k^2), q = d^2 / r^2 and
        # g = exp(1 - q), the pattern is (bulge, -drop - bulge, ring, -ring) . (1, w, q g, q g w)
        # times the sensitivity and the lag's 1 - a, folded into the exponents as log(s (1 - a)).
        # The exponents, q and the pdc gain's -d^2 / 2k_pdc^2 come from one product with
        # (p, |p|^2, 1): d^2 = |r|^2 - 2 r.p + |p|^2.
        centres = np.asarray(params.electrode_centre_mm, dtype=np.float64)
        c2 = np.concatenate([centres, centres])
        refs = np.concatenate([c2, c2, c2, ELECTRODE_SURFACE_MM, c2, c2])
        k_w = -1.0 / (2.0 * c.kernel_mm**2)
        k_q = -1.0 / c.bulge_ring_mm**2
        scale = np.repeat([k_w, k_q, k_w + k_q, -1.0 / (2.0 * c.pdc_kernel_mm**2), -k_q],
                          [_N2, _N2, _N2, _N, 2 * _N2])
        sens = np.asarray(params.sensitivity, dtype=np.float64)
        lag_sens = np.concatenate([b_fast * sens, b_slow * sens])
        with np.errstate(divide="ignore"):  # a lag of no weight (1 - a = 0) or a dead electrode
            log_sens = np.log(lag_sens)
        offset = np.concatenate([log_sens, 1.0 + log_sens, 1.0 + log_sens, np.zeros(_N),
                                 np.zeros(2 * _N2)])
        self._dist_matrix = np.column_stack([-2.0 * refs * scale[:, None], scale,
                                             scale * np.sum(refs**2, axis=1) + offset])
        self._point = np.zeros(5)
        self._point[4] = 1.0
        self._arg = np.empty(5 * _N2 + _N)
        self._arg_exp = self._arg[:3 * _N2 + _N]
        self._q = self._arg[3 * _N2 + _N:]  # q twice: once per g term
        terms = np.empty(4 * _N2 + _N)
        terms[:_N2] = lag_sens
        self._terms = terms[:4 * _N2].reshape(4, _N2)  # s, s w, s g, s g w -> s q g, s q g w
        self._exp_out = terms[_N2:]
        self._exp_gain = terms[4 * _N2:]
        self._ring_terms = terms[2 * _N2:4 * _N2]
        self._pattern_coef = np.array([c.bulge_counts, -c.drop_counts - c.bulge_counts,
                                       c.bulge_ring_counts, -c.bulge_ring_counts])
        self._lag_pattern = np.zeros(_N2)
        self._gain_matrix = np.column_stack([np.asarray(params.pdc_gain_nodes, np.float64),
                                             np.ones(_N)])
        self._gain_sums = np.empty(2)
        self._pdc_gain = 0.0
        self._pattern_at: tuple[float, ...] | None = None

        # pdc force term smin(F, F_sat) (model.pdc_force_term) in scalar form
        k = c.pdc_knee_per_n
        self._knee_k = k
        self._knee_ks = -k * c.pdc_saturation_n
        self._knee_zero = float(np.log1p(np.exp(-k * c.pdc_saturation_n)) / k)

        # tac: high-pass of tdc_true (model._highpass) at rest on the first sample
        tau = 1.0 / (2.0 * np.pi * c.tac_highpass_hz)
        self._tac_b = float(tau / (tau + dt))
        self._tac_x0 = 0.0
        self._tac_z = 0.0

        # bursts: a ring of the coming messages' pac samples
        width = int(np.ceil(6 * c.burst_decay_s / dt_pac))
        self._burst_tau = np.arange(width) * dt_pac
        at = N_PAC // 2 + np.arange(width)
        self._burst_rows_ahead, self._burst_cols = at // N_PAC, at % N_PAC
        self._bursts = np.zeros((int(self._burst_rows_ahead[-1]) + 1, N_PAC))
        self._burst_row = 0
        self._burst_left = 0
        self._touching = False

        self._buf = np.zeros(_WIDTH)
        self._noisy = np.empty(_WIDTH)
        self._pac = self._buf[_PAC]
        self._hi = np.full(_WIDTH, FULL_SCALE)
        self._lo = np.zeros(_WIDTH)
        self._unplugged_sample = SensorSample(
            electrodes=np.zeros(_N, np.int16), pdc=UNPLUGGED_PDC, tdc=0, tac=UNPLUGGED_TAC,
            pac=np.zeros(N_PAC, np.int16), celsius=math.nan, tdc_true=math.nan)

    @property
    def samples(self) -> int:
        """Samples stepped so far."""
        return self._j

    @property
    def t_s(self) -> float:
        """Seconds since power-on of the next sample."""
        return self.t0_s + self._j * self.dt_s

    def step(self, force_n: float, point_mm: npt.ArrayLike, *, press_gain: float = 1.0,
             pdc_press_gain: float = 1.0, object_c: float = 25.0, coupling_per_s: float = 0.0,
             slide_mm_s: float = 0.0) -> SensorSample:
        """The next sample, the contact holding since the previous one (a ``ContactTrack`` row).

        Args:
            force_n: Normal force, N (no contact at 0 or below).
            point_mm: Contact point on the skin, BioTac frame, mm (3; ignored without force).
            press_gain: Multiplier of the electrode response of the current press.
            pdc_press_gain: Multiplier of the pdc response of the current press.
            object_c: Temperature of the touched object, C.
            coupling_per_s: Thermal coupling rate toward ``object_c`` while touching, 1/s.
            slide_mm_s: Sliding speed of the contact, mm/s (pac noise).

        Returns:
            The sample's counts.
        """
        j = self._j
        self._j = j + 1
        if self._unplugged:
            return self._unplugged_sample
        t = self.t0_s + j * self.dt_s
        f = float(force_n)
        touching = f > self._threshold
        inputs = self._inputs

        # temperature: exact on pieces of constant input; sample j's input holds over
        # (t_{j-1}, t_j], a new piece starts where the rate or the equilibrium changes
        a_h = self._a_h
        a_c = float(coupling_per_s) if touching else 0.0
        a = a_h + a_c
        teq = (self._a_h_end + a_c * float(object_c)) / a
        piece = self._piece
        if j == 0:
            p = self.params
            piece = (a, teq, p.end_c + (p.start_c - p.end_c) * math.exp(-a_h * t), t)
            self._piece = piece
        elif a != piece[0] or teq != piece[1]:
            piece = (a, teq, self._temp, self._t_prev)
            self._piece = piece
        temp = teq + (piece[2] - teq) * math.exp(-a * (t - piece[3]))
        self._temp, self._t_prev = temp, t
        tdc_true = _TDC_NUMERATOR / (math.exp(4025.0 / (temp + 273.15)) + 46555.0)
        inputs[_IN_TDC] = tdc_true

        # electrodes and pdc: the contact response through its lags
        pdc_inst = 0.0
        if f > 0:
            at = tuple(point_mm.tolist() if isinstance(point_mm, np.ndarray)
                       else map(float, point_mm))  # type: ignore[arg-type]
            if at != self._pattern_at:  # a held contact keeps its pattern
                self._contact_pattern(*at)
                self._pattern_at = at
            lags = self._lags
            lags *= self._lag_a
            sat = -math.expm1(-f / self._force_scale) * float(press_gain)
            np.multiply(self._lag_pattern, sat, out=self._lag_in)
            lags += self._lag_in
            self._lagging = True
            x = -self._knee_k * f
            hi, lo = (x, self._knee_ks) if x > self._knee_ks else (self._knee_ks, x)
            smin = -(hi + math.log1p(math.exp(lo - hi))) / self._knee_k + self._knee_zero
            pdc_inst = self._pdc_gain * float(pdc_press_gain) * smin
        elif self._lagging:
            self._lags *= self._lag_a
        pc = self._b_pdc * pdc_inst + self._a_pdc * self._pdc_lag
        self._pdc_lag = pc
        inputs[_IN_PDC] = pc

        # tac: first-order high-pass of tdc_true (lfilter's direct form, as model._highpass)
        if j == 0:
            self._tac_x0 = tdc_true
        b = self._tac_b
        xt = tdc_true - self._tac_x0
        yt = b * xt + self._tac_z
        self._tac_z = -b * xt + b * yt
        inputs[_IN_TAC] = yt

        # pac: the high-pass of the pdc contact term over the message's 20 samples
        d = (pc - self._pdc_prev) / N_PAC if j else 0.0
        self._pdc_prev = pc
        inputs[_IN_PAC_Y] = self._pac_y
        inputs[_IN_PAC_D] = d
        self._pac_y = self._pac_bn * self._pac_y + self._pac_dn * d

        buf = self._buf
        np.dot(self._matrix, inputs, out=buf)
        if j and touching != self._touching:
            self._add_burst()
        self._touching = touching
        if self._burst_left:
            row = self._bursts[self._burst_row]
            self._pac += row
            row.fill(0.0)
            self._burst_row = (self._burst_row + 1) % self._bursts.shape[0]
            self._burst_left -= 1

        if self._noise_at == NOISE_BLOCK:
            self._noise_rng.standard_normal(out=self._noise)
            self._noise *= self._noise_std
            self._noise_at = 0
        noisy = self._noisy
        np.add(buf, self._noise[self._noise_at], out=noisy)
        self._noise_at += 1
        if slide_mm_s > 0 and f > 0:
            std = self.constants.slide_counts_per_n_mm_s * float(slide_mm_s) * f
            noisy[_PAC] += std * self._event_rng.standard_normal(N_PAC)
        np.rint(noisy, out=noisy)
        np.minimum(noisy, self._hi, out=noisy)
        np.maximum(noisy, self._lo, out=noisy)
        out = noisy.astype(np.int16)
        pdc, tdc, tac = out[_SCALARS].tolist()
        return SensorSample(out[_E], pdc, tdc, tac, out[_PAC], temp, tdc_true)

    @property
    def noise_free(self) -> FloatArray:
        """The last sample before white noise, sliding noise and rounding: 19 electrodes, pdc,
        tdc, tac and the 20 pac values (bursts included), a copy."""
        return self._buf.copy()

    def _contact_pattern(self, px: float, py: float, pz: float) -> None:
        """Each lag's input per unit saturation, and the pdc gain, at a contact point."""
        v = self._point
        v[0], v[1], v[2], v[3] = px, py, pz, px * px + py * py + pz * pz
        np.dot(self._dist_matrix, v, out=self._arg)
        np.exp(self._arg_exp, out=self._exp_out)  # s w, s g, s g w, the pdc gain's weights
        self._ring_terms *= self._q
        np.dot(self._pattern_coef, self._terms, out=self._lag_pattern)
        np.dot(self._exp_gain, self._gain_matrix, out=self._gain_sums)
        nodes, weights = self._gain_sums.tolist()
        self._pdc_gain = nodes / weights

    def _add_burst(self) -> None:
        """A decaying sine from the middle of this message on (contact made or broken)."""
        c = self.constants
        r = self._event_rng
        amp = c.burst_counts * math.exp(0.4 * r.standard_normal())
        sign = -1.0 if r.random() < 0.5 else 1.0
        freq = c.burst_hz * math.exp(0.2 * r.standard_normal())
        tt = self._burst_tau
        rows = (self._burst_row + self._burst_rows_ahead) % self._bursts.shape[0]
        self._bursts[rows, self._burst_cols] += (sign * amp * np.exp(-tt / c.burst_decay_s)
                                                 * np.sin(2 * np.pi * freq * tt))
        self._burst_left = self._bursts.shape[0]


def _lag_coefficients(dt: float, tau: float) -> tuple[float, float]:
    """(a, 1 - a) of a first-order low-pass, a = exp(-dt / tau) (model._lag; none at tau 0)."""
    if tau <= 0:
        return 0.0, 1.0
    a = float(np.exp(-dt / tau))
    return a, 1.0 - a
