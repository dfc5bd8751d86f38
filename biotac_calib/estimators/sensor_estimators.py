"""The runtime force and contact estimators of a calibration, one sample at a time or many.

Two kinds, from a sensor's calibration sections (``Calibration.sensors[<id>]``):

- ``idw``: the contact point of the ``contact`` section (eq. 3.8 or 3.11 at its exponent) on
  the normalized electrodes, then eq. 3.14 with the ``pdc`` section's transfer functions at
  that point and the normalized pdc: what ``evaluate`` draws as ``idw_estimated_contact``
  (from the replay's normalized electrodes, not the ``electrodes`` section's calibrated ones);
- ``learned``: the ``learned`` section's ridge models (``learned.model_from_section``).

``estimate_many`` is the array functions themselves (``force.estimated_contact`` and
``force.normal_force_idw``, or ``LearnedModel.predict_force`` / ``predict_contact``).
``estimate`` gives the same numbers for one sample without their per-call set-up: the
section's arrays are parsed once, eq. 3.8/3.11 repeats the arithmetic of
``contact.contact_points`` operation for operation (the float32 ``log`` and ``exp`` of the same
values, the weighted sums in ``contact.weighted_sums``' order, the projection's float64
operations and numpy's ``hypot``), so the contact point is the array path's to the bit, on any
machine; eq. 3.14 is the same float64 formula with its operations ordered differently
(measured 7e-16 N), and the learned models' coefficients are folded into per-power blocks
(their sums are ordered differently: measured 2e-15 N, 2e-14 mm). See "Across machines" in
``docs/guarantees.md``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from biotac_calib.calibration import WRITERS, Calibration, require_section
from biotac_calib.calibration.sections.learned_section import (
    LearnedModel,
    model_from_section,
    n_power_columns,
)
from biotac_calib.core.errors import CalibrationFileError, OptionError
from biotac_calib.core.geometry import (
    ELECTRODE_POSITIONS_MM,
    ELECTRODE_SURFACE_MM,
    N_ELECTRODES,
    SKIN_RADIUS_MM,
)
from biotac_calib.estimators.contact_point import positions4
from biotac_calib.estimators.force_idw import EXACT_HIT_MM, estimated_contact, normal_force_idw

FloatArray = npt.NDArray[np.float64]
Kind = Literal["idw", "learned"]
KINDS: tuple[str, ...] = ("idw", "learned")
"""Estimator kinds: eq. 3.11/3.8 + eq. 3.14, and the learned ridge models."""
SECTIONS: dict[str, tuple[str, ...]] = {"idw": ("contact", "pdc"), "learned": ("learned",)}
"""The calibration sections each kind reads."""
_NAN3 = (math.nan, math.nan, math.nan)


class ForceEstimator(ABC):
    """Normal force and contact point of normalized (tared) electrodes and pdc.

    Build one with ``from_calibration`` (a sensor's sections) or ``for_sensor`` (a calibration
    and a sensor id).

    Attributes:
        kind: ``idw`` or ``learned``.
    """

    kind: str = ""

    @classmethod
    def from_calibration(cls, calibration_sections: Mapping[str, Any], *, kind: Kind,
                         sensor_id: str | None = None) -> ForceEstimator:
        """The estimator of ``kind`` from one sensor's sections.

        Args:
            calibration_sections: ``{section name: section}`` of one sensor, e.g.
                ``Calibration.sensors['ff']``.
            kind: ``idw`` (sections ``contact`` and ``pdc``) or ``learned`` (``learned``).
            sensor_id: The sensor, named in the error of a missing section.

        Raises:
            OptionError: An unknown kind.
            CalibrationFileError: A missing section (naming the command that writes it) or a
                malformed one.
        """
        if kind not in KINDS:
            raise OptionError("kind", f"must be one of {', '.join(KINDS)}, not {kind!r}")
        for name in SECTIONS[kind]:
            if calibration_sections.get(name) is None:
                whose = f" for sensor {sensor_id}" if sensor_id else ""
                raise CalibrationFileError(
                    f"the calibration has no {name} section{whose} (the {kind} estimator "
                    f"needs it); write it with biotac-calib {WRITERS[name]}")
        if kind == "idw":
            return IdwEstimator(calibration_sections["contact"], calibration_sections["pdc"])
        return LearnedEstimator(model_from_section(calibration_sections["learned"]))

    @classmethod
    def for_sensor(cls, calibration: Calibration, sensor_id: str, *, kind: Kind
                   ) -> ForceEstimator:
        """``from_calibration`` of ``calibration.sensors[sensor_id]``; a missing section is
        ``calibration.require_section``'s error (it lists the sensors that have one)."""
        if kind not in KINDS:
            raise OptionError("kind", f"must be one of {', '.join(KINDS)}, not {kind!r}")
        sections = {name: require_section(calibration, sensor_id, name)
                    for name in SECTIONS[kind]}
        return cls.from_calibration(sections, kind=kind, sensor_id=sensor_id)

    @abstractmethod
    def estimate(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: float
                 ) -> tuple[float, FloatArray]:
        """Force (N) and contact point (3, mm; NaNs without an estimate) of one sample."""

    @abstractmethod
    def estimate_many(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: npt.ArrayLike
                      ) -> tuple[FloatArray, FloatArray]:
        """Forces (m, N) and contact points (m x 3, mm) of m samples (m x 19 and m)."""


def _one_sample(electrodes: npt.ArrayLike) -> FloatArray:
    e = np.asarray(electrodes, dtype=np.float64)
    if e.shape != (N_ELECTRODES,):
        raise ValueError(f"normalized_electrodes must be 19 values, got shape {e.shape}")
    return e


def _projected(x: float, y: float, z: float, radius: float) -> tuple[float, float, float]:
    """``geometry.project_to_surface`` of one point, in scalars (its operations, bit for bit:
    the same float64 operations in the same order, and numpy's ``hypot``, not ``math.hypot``,
    which rounds otherwise in ~0.6 % of points)."""
    if x >= 0:
        norm = math.sqrt(x * x + y * y + z * z)
        if norm == 0:
            return _NAN3
        s = radius / norm
        return x * s, y * s, z * s
    norm = float(np.hypot(y, z))
    if norm == 0 or math.isnan(norm):
        return _NAN3 if norm == 0 else (x, math.nan, math.nan)
    s = radius / norm
    return x, y * s, z * s


class IdwEstimator(ForceEstimator):
    """Eq. 3.14 at the contact point of eq. 3.11 (``improved``) or 3.8 (``original``).

    Args:
        contact_section: ``sensors.<id>.contact`` (``method``, ``exponent``, ``radius_mm``).
        pdc_section: ``sensors.<id>.pdc`` (transfer functions per electrode location).
    """

    kind = "idw"

    def __init__(self, contact_section: Mapping[str, Any], pdc_section: Mapping[str, Any]
                 ) -> None:
        from biotac_calib.calibration.sections.pdc_section import transfer_arrays

        exponent = contact_section.get("exponent", 1.0)
        if (isinstance(exponent, bool) or not isinstance(exponent, (int, float))
                or not (math.isfinite(exponent) and exponent > 0)):
            raise CalibrationFileError(f"contact.exponent must be a finite number > 0, not "
                                       f"{exponent!r}")
        # the method and the exponent's presence, as force.estimated_contact checks them
        estimated_contact(np.zeros((1, N_ELECTRODES)), contact_section)
        self.contact_section = dict(contact_section)
        self.pdc_section = dict(pdc_section)
        self._improved = str(contact_section["method"]) == "improved"
        self._radius = float(contact_section.get("radius_mm", SKIN_RADIUS_MM))
        self._n32 = np.float32(exponent)
        self._p4 = positions4(ELECTRODE_POSITIONS_MM)  # as contact.iter_weighted_sums
        # the contact is estimated: the slopes fitted for the blend there, where given
        npc, intercept, top = transfer_arrays(pdc_section, contact=contact_section)
        self._npc = npc.tolist()
        self._intercept = intercept.tolist()
        self._top = top
        # the nearest electrodes are ranked by |r|^2 - 2 r.p (one product), their distances
        # then taken as geometry.nearest_electrodes takes them
        self._rank_matrix = np.column_stack([-2.0 * ELECTRODE_SURFACE_MM,
                                             np.sum(ELECTRODE_SURFACE_MM**2, axis=1)])
        self._surface = ELECTRODE_SURFACE_MM.tolist()
        self._point = np.ones(4)
        self._rank = np.empty(N_ELECTRODES)
        self._zero = np.zeros(N_ELECTRODES)
        self._w = np.empty(N_ELECTRODES, dtype=np.float32)
        self._unpressed = np.empty(N_ELECTRODES, dtype=bool)
        self._zero32 = np.zeros(N_ELECTRODES, dtype=np.float32)
        self._products = np.empty((N_ELECTRODES, 4), dtype=np.float32)
        self._partial = np.empty((N_ELECTRODES, 4), dtype=np.float32)

    def _contact(self, e: FloatArray) -> tuple[float, float, float]:
        """``force.estimated_contact`` of one row, as floats (NaNs without an estimate)."""
        # contact.log_ratios and iter_weighted_sums (its first exponent: exp(n L)), one row
        if self._improved:
            # where(e < 0, -e, 0) / peak as e / min(e) over the negative e: the same numbers
            a = np.fmin(e, self._zero)  # a NaN electrode counts as not pressed, as there
            low = min(a.tolist())
            if not low < 0:  # contact.undefined_mask: no pressed electrode
                return _NAN3
            a /= low
        else:
            a = np.abs(e)
            peak = max(a.tolist())  # a NaN electrode makes every weight NaN, as there
            if not peak > 0:  # every electrode 0 (or that NaN)
                return _NAN3
            a /= peak
        r = a.astype(np.float32)
        # log(0) = -inf weighs 0: log of 1 there instead, and the weight 1 it gives taken off
        unpressed, w = self._unpressed, self._w
        np.equal(r, self._zero32, out=unpressed)
        np.add(r, unpressed, out=w)
        np.log(w, out=w)
        w *= self._n32
        np.exp(w, out=w)
        w -= unpressed
        # contact.weighted_sums of one sample: w_0 p_0, then + w_i p_i in electrode order
        np.multiply(w[:, None], self._p4, out=self._products)
        np.add.accumulate(self._products, axis=0, out=self._partial)
        sx, sy, sz, sw = self._partial[-1].tolist()
        return _projected(sx / sw, sy / sw, sz / sw, self._radius)

    def _force(self, p: float, x: float, y: float, z: float) -> float:
        """Eq. 3.14 of one sample at a contact point (``force.normal_force_idw`` of one row)."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)) or math.isnan(p):
            return math.nan
        v = self._point
        v[0], v[1], v[2] = x, y, z
        rank = self._rank
        np.dot(self._rank_matrix, v, out=rank)
        # the 5 first by the product's rounding hold the 3 nearest by the exact distances
        # (they would differ only on distances equal to ~1e-14 mm)
        near = rank.argsort()[:5].tolist()
        ranked = []
        for i in near:
            rx, ry, rz = self._surface[i]
            dx, dy, dz = x - rx, y - ry, z - rz
            ranked.append((math.sqrt(dx * dx + dy * dy + dz * dz), i))
        ranked.sort()  # by distance, then index: the stable argsort of the array path
        (d0, i0), (d1, i1), (d2, i2) = ranked[:3]
        top = self._top
        t0, t1, t2 = (min(max(p * self._npc[i] + self._intercept[i], 0.0), top)
                      for i in (i0, i1, i2))
        if d0 <= EXACT_HIT_MM:
            return t0
        w0, w1, w2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
        return (w0 * t0 + w1 * t1 + w2 * t2) / (w0 + w1 + w2)

    def contact(self, normalized_electrodes: npt.ArrayLike) -> FloatArray:
        """The contact point (3, mm) of one sample: ``force.estimated_contact`` of one row."""
        return np.array(self._contact(_one_sample(normalized_electrodes)))

    def force_at(self, normalized_pdc: float, contact_mm: npt.ArrayLike) -> float:
        """Eq. 3.14 of one sample at a contact point (``force.normal_force_idw`` of one row)."""
        x, y, z = np.asarray(contact_mm, dtype=np.float64).reshape(3).tolist()
        return self._force(float(normalized_pdc), x, y, z)

    def estimate(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: float
                 ) -> tuple[float, FloatArray]:
        """Force (N) and contact point (3, mm; NaNs without an estimate) of one sample."""
        c = self._contact(_one_sample(normalized_electrodes))
        return self._force(float(normalized_pdc), *c), np.array(c)

    def estimate_many(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: npt.ArrayLike
                      ) -> tuple[FloatArray, FloatArray]:
        """``force.normal_force_idw`` at ``force.estimated_contact`` of m samples."""
        c = estimated_contact(normalized_electrodes, self.contact_section)
        p = np.asarray(normalized_pdc, dtype=np.float64).reshape(-1)
        return normal_force_idw(p, c, self.pdc_section, contact=self.contact_section), c


class LearnedEstimator(ForceEstimator):
    """The ``learned`` section's ridge models of the force and the contact point.

    Args:
        model: The models (``learned.model_from_section``).
    """

    kind = "learned"

    def __init__(self, model: LearnedModel) -> None:
        self.model = model
        d = model.degree
        q = n_power_columns(d)
        n = N_ELECTRODES
        # outputs: force, contact x, y, z; coefficients per standardized column
        coef = np.column_stack([model.coef_force, model.coef_contact.T])  # p x 4
        w = coef / model.scale[:, None]
        intercept = np.concatenate([[model.intercept_force], model.intercept_contact])
        self._const = (intercept - model.mean @ w).tolist()
        self._w_pdc = w[0].tolist()
        self._w_mag = w[1].tolist()
        # one product of (u, u^2, .., u^d) gives, per output, the sums over the u^k, the
        # pdc u^k and the mag u^k columns (12 values), and B u (4 x 19, from u's rows): the
        # products' part is the quadratic form u' B u (learned.linear_predict)
        blocks = np.zeros((d * n, 12 + 4 * n))
        for k in range(d):
            at = n_power_columns(k)
            rows = slice(k * n, (k + 1) * n)
            blocks[rows, 0:4] = w[at:at + n]
            blocks[rows, 4:8] = w[at + n:at + 2 * n]
            blocks[rows, 8:12] = w[at + 2 * n:at + 3 * n]
        if d >= 2:
            i, j = np.triu_indices(n, 1)  # the products' order (learned._PAIRS)
            b = np.zeros((4, n, n))
            b[:, i, j] = w[q:].T
            blocks[:n, 12:] = b.reshape(4 * n, n).T
        self._blocks = blocks
        self._quad = d >= 2
        self._degree = d
        self._u = np.empty(d * n)
        self._radius = model.radius_mm

    def estimate(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: float
                 ) -> tuple[float, FloatArray]:
        """Force (N, >= 0) and contact point (3, mm, on the skin) of one sample."""
        e = _one_sample(normalized_electrodes)
        p = float(normalized_pdc)
        mag = math.sqrt(float(e @ e))
        u = self._u
        n = N_ELECTRODES
        u1 = u[:n]
        np.divide(e, mag if mag > 0 else 1.0, out=u1)
        for k in range(1, self._degree):
            np.multiply(u[(k - 1) * n:k * n], u1, out=u[k * n:(k + 1) * n])
        r = u @ self._blocks
        v = r[:12].tolist()
        q = (r[12:].reshape(4, n) @ u1).tolist() if self._quad else [0.0, 0.0, 0.0, 0.0]
        c, wp, wm = self._const, self._w_pdc, self._w_mag
        y = [c[t] + p * wp[t] + mag * wm[t] + v[t] + p * v[4 + t] + mag * v[8 + t] + q[t]
             for t in range(4)]
        force = y[0] if y[0] > 0 else (0.0 if y[0] <= 0 else math.nan)
        return force, np.array(_projected(y[1], y[2], y[3], self._radius))

    def estimate_many(self, normalized_electrodes: npt.ArrayLike, normalized_pdc: npt.ArrayLike
                      ) -> tuple[FloatArray, FloatArray]:
        """``LearnedModel.predict_force`` and ``predict_contact`` of m samples."""
        p = np.asarray(normalized_pdc, dtype=np.float64).reshape(-1)
        return (self.model.predict_force(normalized_electrodes, p),
                self.model.predict_contact(normalized_electrodes, p))
