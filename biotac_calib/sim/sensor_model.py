"""A sensor model fitted from a probe session: the probed BioTac's response, as plain arrays.

The built-in forward model (``sim.model``) is one simulated hand; a user's BioTac is another
sensor. ``SensorModel`` holds what ``fit.sensor_model_fit`` measured on a probe session of that
sensor, and ``SensorModelStepper`` makes a simulated fingertip respond as it did:

* static response of each electrode and of pdc (counts, tared) to a contact at skin point p
  with normal force F: ``features(p, F) @ weights``. The features are the tensor product of
  a point part, 19 normalized Gaussian kernels (width ``kernel_mm``) at the electrodes'
  surface positions, each with its local linear terms ((p - c_k) / kernel, so 4 per kernel),
  and a force part, linear hinges ``max(F - knot, 0)`` at ``force_knots_n`` (the first knot
  is 0: no force, no response). Forces are clipped to ``max_force_n``, the probe's largest,
  so the model never extrapolates in force;
* dynamics: each electrode's response is ``(1 - c) lag(fast) + c lag(slow)`` of the static
  one (skin creep; with c > 0 the loading and unloading branches differ: hysteresis), pdc's
  one first-order lag (first-order lags exact for piecewise-constant input, as ``sim.model``);
* press-to-press spread: the log standard deviation of the per-press gain of the electrode
  and of the pdc response (a grasp draws its press's gains from it);
* noise: white Gaussian per channel (before the rounding to counts), from the idle samples;
* idle counts: the electrodes', pdc's and tdc's idle values. The model holds the sensor at
  the probe session's temperature: it has no warm-up and no thermal contact (a grasp on it
  runs warm); tac and pac are not modelled (a stepped sample holds 0 for them: nothing
  downstream of the grasp's controller reads them).

The file (``docs/calibration-format.md``, "Sensor model file") is YAML with fixed-precision
floats, never pickle; ``load_sensor_model`` validates it into a ``SensorModel``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, N_ELECTRODES
from biotac_calib.core.units import FULL_SCALE
from biotac_calib.sim.model import N_PAC
from biotac_calib.sim.sensor_stream import SensorSample

FloatArray = npt.NDArray[np.float64]

SENSOR_MODEL_FORMAT = "biotac-calib-sensor-model/1"
CHANNELS = N_ELECTRODES + 1
"""Modelled channels: the 19 electrodes, then pdc."""
POINT_TERMS = 4
"""Per kernel: its weight, then its weight times the three offset coordinates."""
NOISE_BLOCK = 512


def point_features(points_mm: npt.ArrayLike, kernel_mm: float) -> FloatArray:
    """The point part of the features: n x (19 * 4), kernel by kernel (w, w dx, w dy, w dz)."""
    p = np.atleast_2d(np.asarray(points_mm, dtype=np.float64))
    diff = p[:, None, :] - ELECTRODE_SURFACE_MM[None, :, :]
    logw = -np.sum(diff**2, axis=-1) / (2.0 * kernel_mm**2)
    logw -= logw.max(axis=1, keepdims=True)
    w = np.exp(logw)
    w /= w.sum(axis=1, keepdims=True)
    out = np.empty((p.shape[0], N_ELECTRODES, POINT_TERMS))
    out[:, :, 0] = w
    out[:, :, 1:] = w[:, :, None] * diff / kernel_mm
    return out.reshape(p.shape[0], N_ELECTRODES * POINT_TERMS)


def force_features(force_n: npt.ArrayLike, knots_n: npt.ArrayLike, max_force_n: float
                   ) -> FloatArray:
    """The force part: n x len(knots), ``max(min(F, F_max) - knot, 0)`` (F below 0 is 0)."""
    f = np.clip(np.asarray(force_n, dtype=np.float64).reshape(-1), 0.0, max_force_n)
    return np.maximum(f[:, None] - np.asarray(knots_n, dtype=np.float64)[None, :], 0.0)


def features(points_mm: npt.ArrayLike, force_n: npt.ArrayLike, kernel_mm: float,
             knots_n: npt.ArrayLike, max_force_n: float) -> FloatArray:
    """n x (76 * len(knots)) features of ``SensorModel.weights`` (point-major)."""
    ph = point_features(points_mm, kernel_mm)
    ps = force_features(force_n, knots_n, max_force_n)
    return (ph[:, :, None] * ps[:, None, :]).reshape(ph.shape[0], -1)


def lag_coefficient(dt_s: float, tau_s: float) -> float:
    """``a`` of the first-order lag ``y_n = a y_(n-1) + (1 - a) x_n`` (0: no lag)."""
    return 0.0 if tau_s <= 0 else float(math.exp(-dt_s / tau_s))


@dataclass(frozen=True)
class SensorModel:
    """A probed BioTac's response (see the module docstring for the model).

    Attributes:
        sensor: The probed sensor's id.
        kernel_mm: Width of the point kernels.
        force_knots_n: Hinge knots of the force part (the first is 0).
        max_force_n: Largest force the probe applied; larger forces are clipped to it.
        weights: (76 * knots) x 20: features -> tared counts of the 19 electrodes and pdc.
        electrode_fast_s, electrode_slow_s, creep_fraction: The electrodes' two lags and the
            slow one's share.
        pdc_lag_s: pdc's lag.
        gain_spread: Log standard deviation of the per-press gain (electrodes, pdc).
        noise: Noise standard deviation before rounding (19 electrodes, pdc, tdc), counts.
        idle: Idle counts (19 electrodes, pdc, tdc).
        press_points_mm: The probe's press points (mean true contact per press), p x 3.
        fidelity: Held-out fidelity of the fit (``fit.sensor_model_fit``), plain values.
        source: Where the model comes from (recording, presses used).
    """

    sensor: str
    kernel_mm: float
    force_knots_n: FloatArray
    max_force_n: float
    weights: FloatArray
    electrode_fast_s: float
    electrode_slow_s: float
    creep_fraction: float
    pdc_lag_s: float
    gain_spread: tuple[float, float]
    noise: FloatArray
    idle: FloatArray
    press_points_mm: FloatArray
    fidelity: dict[str, Any] = field(default_factory=dict)
    source: dict[str, Any] = field(default_factory=dict)

    def response(self, points_mm: npt.ArrayLike, force_n: npt.ArrayLike) -> FloatArray:
        """Static tared response, n x 20 (19 electrodes, pdc), counts."""
        return features(points_mm, force_n, self.kernel_mm, self.force_knots_n,
                        self.max_force_n) @ self.weights

    def describe(self) -> str:
        """One line naming the sensor and what the model was fitted on."""
        presses = self.source.get("presses")
        where = self.source.get("recording")
        of = f" from {presses} presses" if presses is not None else ""
        return f"a model of sensor {self.sensor} fitted{of}" + (f" of {where}" if where else "")

    def to_dict(self) -> dict[str, Any]:
        """The file's content (plain values; ``dump_yaml`` fixes the precision)."""
        return {
            "format": SENSOR_MODEL_FORMAT,
            "sensor": self.sensor,
            "electrodes": N_ELECTRODES,
            "kernel_mm": float(self.kernel_mm),
            "force_knots_n": [float(x) for x in self.force_knots_n],
            "max_force_n": float(self.max_force_n),
            "weights": {"electrodes": self.weights[:, :N_ELECTRODES].T.tolist(),
                        "pdc": self.weights[:, N_ELECTRODES].tolist()},
            "dynamics": {"electrode_fast_s": float(self.electrode_fast_s),
                         "electrode_slow_s": float(self.electrode_slow_s),
                         "creep_fraction": float(self.creep_fraction),
                         "pdc_lag_s": float(self.pdc_lag_s)},
            "gain_spread": {"electrodes": float(self.gain_spread[0]),
                            "pdc": float(self.gain_spread[1])},
            "noise": {"electrodes": self.noise[:N_ELECTRODES].tolist(),
                      "pdc": float(self.noise[N_ELECTRODES]),
                      "tdc": float(self.noise[N_ELECTRODES + 1])},
            "idle": {"electrodes": self.idle[:N_ELECTRODES].tolist(),
                     "pdc": float(self.idle[N_ELECTRODES]),
                     "tdc": float(self.idle[N_ELECTRODES + 1])},
            "press_points_mm": self.press_points_mm.tolist(),
            "fidelity": self.fidelity,
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, data: Any, where: str = "sensor model") -> SensorModel:
        """Validate a file's content. Raises CalibrationFileError naming the bad entry."""
        if not isinstance(data, Mapping):
            raise CalibrationFileError(f"{where} is not a mapping of a sensor model")
        if data.get("format") != SENSOR_MODEL_FORMAT:
            raise CalibrationFileError(
                f"{where} has format {data.get('format')!r}, not {SENSOR_MODEL_FORMAT!r}; make "
                "it with fit-sensor-model")
        if data.get("electrodes") != N_ELECTRODES:
            raise CalibrationFileError(f"{where} is for {data.get('electrodes')!r} electrodes; "
                                       f"a sensor model needs a {N_ELECTRODES}-electrode BioTac")
        sensor = data.get("sensor")
        if not isinstance(sensor, str) or not sensor:
            raise CalibrationFileError(f"{where}: sensor must be a sensor id")
        knots = _array(data, ("force_knots_n",), where)
        if knots.ndim != 1 or knots.size < 1 or knots[0] != 0 or np.any(np.diff(knots) <= 0):
            raise CalibrationFileError(f"{where}: force_knots_n must rise from 0")
        n_feat = N_ELECTRODES * POINT_TERMS * knots.size
        we = _array(data, ("weights", "electrodes"), where, shape=(N_ELECTRODES, n_feat))
        wp = _array(data, ("weights", "pdc"), where, shape=(n_feat,))
        dyn = {k: _number(data, ("dynamics", k), where, 0.0, 10.0) for k in (
            "electrode_fast_s", "electrode_slow_s", "pdc_lag_s")}
        creep = _number(data, ("dynamics", "creep_fraction"), where, 0.0, 1.0)
        noise = np.concatenate([
            _array(data, ("noise", "electrodes"), where, shape=(N_ELECTRODES,)),
            [_number(data, ("noise", k), where, 0.0, 1000.0) for k in ("pdc", "tdc")]])
        if np.any(noise < 0) or np.any(noise > 1000):
            raise CalibrationFileError(f"{where}: noise must be in 0..1000 counts")
        idle = np.concatenate([
            _array(data, ("idle", "electrodes"), where, shape=(N_ELECTRODES,)),
            [_number(data, ("idle", k), where, 0.0, FULL_SCALE) for k in ("pdc", "tdc")]])
        points = _array(data, ("press_points_mm",), where)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1:
            raise CalibrationFileError(f"{where}: press_points_mm must be a list of 3-D points")
        return cls(
            sensor=sensor, kernel_mm=_number(data, ("kernel_mm",), where, 0.1, 50.0),
            force_knots_n=knots,
            max_force_n=_number(data, ("max_force_n",), where, 0.01, 100.0),
            weights=np.column_stack([we.T, wp]), electrode_fast_s=dyn["electrode_fast_s"],
            electrode_slow_s=dyn["electrode_slow_s"], creep_fraction=creep,
            pdc_lag_s=dyn["pdc_lag_s"],
            gain_spread=(_number(data, ("gain_spread", "electrodes"), where, 0.0, 2.0),
                         _number(data, ("gain_spread", "pdc"), where, 0.0, 2.0)),
            noise=noise, idle=idle, press_points_mm=points,
            fidelity=dict(data.get("fidelity") or {}), source=dict(data.get("source") or {}))


def _entry(data: Mapping[str, Any], keys: Sequence[str], where: str) -> Any:
    value: Any = data
    for k in keys:
        if not isinstance(value, Mapping) or k not in value:
            raise CalibrationFileError(f"{where} has no {'.'.join(keys)}")
        value = value[k]
    return value


def _array(data: Mapping[str, Any], keys: Sequence[str], where: str,
           shape: tuple[int, ...] | None = None) -> FloatArray:
    value = _entry(data, keys, where)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationFileError(f"{where}: {'.'.join(keys)} must be numbers") from None
    if shape is not None and arr.shape != shape:
        raise CalibrationFileError(f"{where}: {'.'.join(keys)} has shape {arr.shape}, not "
                                   f"{shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationFileError(f"{where}: {'.'.join(keys)} must be finite numbers")
    return arr


def _number(data: Mapping[str, Any], keys: Sequence[str], where: str, low: float,
            high: float) -> float:
    value = _entry(data, keys, where)
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and low <= value <= high):
        raise CalibrationFileError(f"{where}: {'.'.join(keys)} must be a number in "
                                   f"{low:g}..{high:g}, not {value!r}")
    return float(value)


def dump_sensor_model(model: SensorModel) -> str:
    """The file's text (sorted keys, 6 significant digits)."""
    from biotac_calib.core.yamlio import dump_yaml

    return dump_yaml(model.to_dict(), float_digits=6, flow_lists_only=True)


def load_sensor_model(path: str | Path) -> SensorModel:
    """Read and validate a sensor model file.

    Raises:
        CalibrationFileError: Missing, unreadable, not YAML, another format, a bad entry.
    """
    import yaml

    from biotac_calib.core.yamlio import load_yaml, yaml_error_text

    p = Path(path)
    if not p.is_file():
        what = "is a folder" if p.is_dir() else ("does not exist" if not p.exists() else
                                                  "is not a regular file")
        raise CalibrationFileError(f"sensor model {p} {what}; make one with fit-sensor-model")
    try:
        data = load_yaml(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationFileError(f"cannot read sensor model {p}: {exc}") from None
    except yaml.YAMLError as exc:
        raise CalibrationFileError(f"sensor model {p}{yaml_error_text(exc)}") from None
    return SensorModel.from_dict(data, where=f"sensor model {p}")


class SensorModelStepper:
    """A simulated fingertip that responds as the modelled sensor did, one sample per call
    (``sim.sensor_stream.SensorStepper``'s interface, so the closed loop takes either).

    Args:
        model: The sensor model.
        seed: Noise seed.
        dt_s: Sample period.
    """

    def __init__(self, model: SensorModel, *, seed: int | Sequence[int], dt_s: float = 0.01
                 ) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be finite and > 0, not {dt_s!r}")
        self.model = model
        self.dt_s = float(dt_s)
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))
        self._std = np.asarray(model.noise, dtype=np.float64)  # 19 electrodes, pdc, tdc
        self._noise = np.empty((NOISE_BLOCK, CHANNELS + 1))
        self._noise_at = NOISE_BLOCK
        a_f = lag_coefficient(dt_s, model.electrode_fast_s)
        a_s = lag_coefficient(dt_s, model.electrode_slow_s)
        a_p = lag_coefficient(dt_s, model.pdc_lag_s)
        self._a = np.concatenate([np.full(N_ELECTRODES, a_f), [a_p], np.full(N_ELECTRODES, a_s)])
        self._lag = np.zeros(2 * N_ELECTRODES + 1)
        self._mix = (1.0 - model.creep_fraction, model.creep_fraction)
        self._point: tuple[float, ...] | None = None
        self._by_knot = np.zeros((model.force_knots_n.size, CHANNELS))
        self._idle = np.asarray(model.idle, dtype=np.float64)
        self._pac = np.zeros(N_PAC, np.int16)
        self._j = 0

    @property
    def samples(self) -> int:
        """Samples stepped so far."""
        return self._j

    def step(self, force_n: float, point_mm: npt.ArrayLike, *, press_gain: float = 1.0,
             pdc_press_gain: float = 1.0, object_c: float = 25.0, coupling_per_s: float = 0.0,
             slide_mm_s: float = 0.0) -> SensorSample:
        """The next sample (``object_c``, ``coupling_per_s``, ``slide_mm_s``: not modelled)."""
        del object_c, coupling_per_s, slide_mm_s
        self._j += 1
        m = self.model
        inst = np.zeros(CHANNELS)
        if force_n > 0:
            p = tuple(float(x) for x in np.asarray(point_mm, dtype=np.float64).reshape(3))
            if p != self._point:
                ph = point_features(np.asarray(p)[None, :], m.kernel_mm)[0]
                k = m.force_knots_n.size
                # features are point-major: row = point term * knots + knot
                self._by_knot = np.einsum("p,pkc->kc", ph,
                                          m.weights.reshape(ph.size, k, CHANNELS))
                self._point = p
            inst = force_features([force_n], m.force_knots_n, m.max_force_n)[0] @ self._by_knot
            inst[:N_ELECTRODES] *= press_gain
            inst[N_ELECTRODES] *= pdc_press_gain
        x = np.concatenate([inst, inst[:N_ELECTRODES]])
        self._lag = self._a * self._lag + (1.0 - self._a) * x
        resp = self._lag[:CHANNELS].copy()
        resp[:N_ELECTRODES] = (self._mix[0] * self._lag[:N_ELECTRODES]
                               + self._mix[1] * self._lag[CHANNELS:])
        if self._noise_at == NOISE_BLOCK:
            self._noise = self._rng.standard_normal((NOISE_BLOCK, CHANNELS + 1))
            self._noise_at = 0
        noisy = np.concatenate([resp, [0.0]]) + self._idle + self._std * self._noise[
            self._noise_at]
        self._noise_at += 1
        counts = np.clip(np.rint(noisy), 0.0, FULL_SCALE).astype(np.int16)
        return SensorSample(electrodes=counts[:N_ELECTRODES], pdc=int(counts[N_ELECTRODES]),
                            tdc=int(counts[CHANNELS]), tac=0, pac=self._pac,
                            celsius=math.nan, tdc_true=float(self._idle[CHANNELS]))
