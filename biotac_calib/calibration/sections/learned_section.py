"""Learned estimators of the normal force and the contact point from all channels.

Beyond the thesis (3.5.3 estimates the force with eq. 3.14 from pdc and a contact point):
ridge regression from the 19 tared electrodes and pdc, one model for the normal force and one
for the contact point, after the learned models of Sundaralingam et al. (ICRA 2019). This
module holds the models as they run (features, prediction, the calibration section); they are
fitted and scored on held-out presses in ``fit.learned``.

Features (``features``, degree d): the electrode pattern splits into its magnitude ``mag = |e|``
(counts) and its direction ``u = e / |e|`` (a unit 19-vector; zero when every electrode is 0).
The columns are pdc, mag, the per-electrode powers ``u_i^k`` (k = 1..d) and each power times
pdc and times mag (``57 d + 2``), and from degree 2 the 171 products ``u_i u_j``. The force
model uses the powers only: pdc x direction is eq. 3.14's structure (a pdc gain that depends
on where the press is), and mag brings the electrode response, whose press-to-press gain is
independent of pdc's. The products locate the press better (contact mean error 1.68 -> 1.43 mm,
median 1.13 -> 0.74 mm on a 120-press synthetic session) but made the force worse (median
0.049 -> 0.063 N): the gain map is learnt from one contact point per press, too few for 171
more terms.

The force model is fitted on samples up to ``max_force_n`` (pdc saturates near 2 N; fitted on
every force the saturated samples pull the linear range off, measured: 0.30 N instead of
0.05 N median error below 2 N); beyond it it extrapolates. Predicted forces are clipped at 0.
The contact model is fitted on every sample; its 3-D point is projected onto the skin
(eq. 3.9/3.10).

A model is plain arrays: ``learned_section`` / ``model_from_section`` (the calibration's
``learned`` section: at degree 2, 6 x 287 numbers, about 30 kB of YAML, so it stays in the
file rather than in an ``.npz`` beside it whose digest could go stale). Its numbers are rounded
to the calibration's 9 significant digits when fitted, so a model rebuilt from the file
predicts exactly as the fitted one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import N_ELECTRODES, SKIN_RADIUS_MM, project_to_surface

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

KIND = "ridge-poly"
"""The ``kind`` of the section this module writes and reads."""
MAX_DEGREE = 4
"""Highest polynomial degree (401 features)."""
SIGNIFICANT_DIGITS = 9
"""Digits of the calibration file (``calibration.SIGNIFICANT_DIGITS``); models are rounded to it."""


# ---------------------------------------------------------------------------------------------
# features


_PAIRS = [(i, j) for i in range(N_ELECTRODES) for j in range(i + 1, N_ELECTRODES)]


def n_power_columns(degree: int) -> int:
    """Columns before the electrode products: pdc, mag and the powers with their products
    with pdc and mag, ``57 degree + 2``."""
    return 2 + 3 * N_ELECTRODES * degree


def n_features(degree: int) -> int:
    """Columns of ``features`` at ``degree``: ``57 degree + 2``, and 171 more from degree 2."""
    return n_power_columns(degree) + (len(_PAIRS) if degree >= 2 else 0)


def feature_names(degree: int) -> list[str]:
    """Names of the feature columns: ``pdc``, ``mag``; per power k = 1..degree the 19
    ``u<i>^k``, the 19 ``pdc*u<i>^k`` and the 19 ``mag*u<i>^k`` (``^1`` is not written); from
    degree 2 the 171 products ``u<i>*u<j>`` (i < j)."""
    _check_degree(degree)
    names = ["pdc", "mag"]
    for k in range(1, degree + 1):
        powers = [f"u{i + 1}" if k == 1 else f"u{i + 1}^{k}" for i in range(N_ELECTRODES)]
        names += [*powers, *(f"pdc*{q}" for q in powers), *(f"mag*{q}" for q in powers)]
    if degree >= 2:
        names += [f"u{i + 1}*u{j + 1}" for i, j in _PAIRS]
    return names


def model_columns(target: str, degree: int, of_degree: int) -> IntArray:
    """Columns of ``features(.., of_degree)`` that the ``target`` model of ``degree`` uses:
    the powers up to ``degree``, and for ``contact`` from degree 2 the electrode products."""
    cols = np.arange(n_power_columns(degree))
    if target == "contact" and degree >= 2:
        cols = np.concatenate([cols, n_power_columns(of_degree) + np.arange(len(_PAIRS))])
    return cols.astype(np.int64)


def _check_degree(degree: int) -> None:
    if isinstance(degree, bool) or not isinstance(degree, int) or not 1 <= degree <= MAX_DEGREE:
        raise ValueError(f"degree must be an integer in 1..{MAX_DEGREE}, not {degree!r}")


def check_inputs(electrodes: npt.ArrayLike, pdc: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    e = np.asarray(electrodes, dtype=np.float64)
    p = np.atleast_1d(np.asarray(pdc, dtype=np.float64))
    if e.ndim == 1:
        e = e[None, :]
    if e.ndim != 2 or e.shape[1] != N_ELECTRODES or p.shape != (e.shape[0],):
        raise ValueError(f"electrodes must be m x 19 and pdc m, got {e.shape} and {p.shape}")
    return e, p


def _powers(electrodes: npt.ArrayLike, pdc: npt.ArrayLike, degree: int, columns: int
            ) -> tuple[FloatArray, FloatArray]:
    """A matrix of ``columns`` columns, its first ``n_power_columns(degree)`` filled (pdc, mag,
    powers and their products), and the direction ``u`` (m x 19)."""
    _check_degree(degree)
    e, p = check_inputs(electrodes, pdc)
    mag = np.sqrt(np.einsum("ij,ij->i", e, e))
    u = e / np.where(mag > 0, mag, 1.0)[:, None]
    out = np.empty((e.shape[0], columns))
    out[:, 0], out[:, 1] = p, mag
    power = u.copy()
    for k in range(degree):
        at = n_power_columns(k)
        out[:, at:at + N_ELECTRODES] = power
        out[:, at + N_ELECTRODES:at + 2 * N_ELECTRODES] = p[:, None] * power
        out[:, at + 2 * N_ELECTRODES:at + 3 * N_ELECTRODES] = mag[:, None] * power
        power = power * u
    return out, u


def features(electrodes: npt.ArrayLike, pdc: npt.ArrayLike, degree: int) -> FloatArray:
    """The feature matrix (m x ``n_features(degree)``) of tared electrodes (m x 19, counts) and
    pdc (m, counts), columns as ``feature_names``. A non-finite input gives a non-finite row."""
    out, u = _powers(electrodes, pdc, degree, n_features(degree))
    if degree >= 2:
        i, j = np.array(_PAIRS).T
        out[:, n_power_columns(degree):] = u[:, i] * u[:, j]
    return out


def linear_predict(electrodes: npt.ArrayLike, pdc: npt.ArrayLike, degree: int, *,
                   mean: FloatArray, scale: FloatArray, coef: FloatArray,
                   intercept: FloatArray) -> FloatArray:
    """``((features - mean) / scale) @ coef + intercept`` (m x t for coef p x t) without
    building the 171 product columns: their part is the quadratic form ``u' B u``, B holding
    the products' coefficients (a 19 x 19 matrix per output instead of m x 171 numbers)."""
    q = n_power_columns(degree)
    head, u = _powers(electrodes, pdc, degree, q)
    y = ((head - mean[:q]) / scale[:q]) @ coef[:q] + intercept
    if degree >= 2:
        w = coef[q:] / scale[q:, None]
        b = np.zeros((coef.shape[1], N_ELECTRODES, N_ELECTRODES))
        i, j = np.array(_PAIRS).T
        b[:, i, j] = w.T
        quad = np.stack([np.einsum("mi,mi->m", u @ bt, u) for bt in b], axis=1)
        y += quad - (mean[q:] / scale[q:]) @ coef[q:]
    return np.asarray(y)


# ---------------------------------------------------------------------------------------------
# the model


def rounded(a: npt.ArrayLike) -> FloatArray:
    from biotac_calib.core.yamlio import to_plain

    return np.asarray(to_plain(np.asarray(a, dtype=np.float64), float_digits=SIGNIFICANT_DIGITS),
                      dtype=np.float64)


@dataclass(frozen=True, eq=False)
class LearnedModel:
    """A fitted pair of ridge models (see the module docstring).

    Attributes:
        degree: Polynomial degree of the features (the higher of the two models').
        mean, scale: Standardization of the feature columns (p each).
        alpha_force, alpha_contact: Ridge penalties chosen by cross validation.
        coef_force: p; intercept_force: N.
        coef_contact: 3 x p; intercept_contact: 3 (mm, before the projection on the skin).
        degree_force, degree_contact: Each model's own degree (its coefficients of higher
            powers are 0).
        radius_mm: Skin radius of the projection.
        force_range_n: Forces the force model was fitted on (N): least, greatest.
        samples, presses: What it was fitted on.
        heldout: Held-out figures of the fit (nested press folds), see ``heldout_summary``.
    """

    degree: int
    mean: FloatArray
    scale: FloatArray
    alpha_force: float
    coef_force: FloatArray
    intercept_force: float
    alpha_contact: float
    coef_contact: FloatArray
    intercept_contact: FloatArray
    degree_force: int = 0
    degree_contact: int = 0
    radius_mm: float = SKIN_RADIUS_MM
    force_range_n: tuple[float, float] = (0.0, math.inf)
    samples: int = 0
    presses: int = 0
    heldout: dict[str, float | None] = field(default_factory=dict)

    @property
    def features(self) -> list[str]:
        """Names of the feature columns."""
        return feature_names(self.degree)

    def predict_force(self, electrodes: npt.ArrayLike, pdc: npt.ArrayLike) -> FloatArray:
        """Normal force (N, >= 0) of tared electrodes (m x 19) and pdc (m)."""
        f = linear_predict(electrodes, pdc, self.degree, mean=self.mean, scale=self.scale,
                           coef=self.coef_force[:, None],
                           intercept=np.array([self.intercept_force]))
        return np.asarray(np.maximum(f[:, 0], 0.0))

    def predict_contact(self, electrodes: npt.ArrayLike, pdc: npt.ArrayLike) -> FloatArray:
        """Contact points on the skin (m x 3, mm) of tared electrodes (m x 19) and pdc (m)."""
        c = linear_predict(electrodes, pdc, self.degree, mean=self.mean, scale=self.scale,
                           coef=self.coef_contact.T, intercept=self.intercept_contact)
        return project_to_surface(c, self.radius_mm)








# ---------------------------------------------------------------------------------------------
# the calibration section


def learned_section(model: LearnedModel) -> dict[str, Any]:
    """The ``sensors.<id>.learned`` section: plain lists and numbers."""
    return {
        "kind": KIND,
        "degree": model.degree,
        "features": model.features,
        "mean": model.mean.tolist(),
        "scale": model.scale.tolist(),
        "alpha_force": model.alpha_force,
        "coef_force": model.coef_force.tolist(),
        "intercept_force": model.intercept_force,
        "alpha_contact": model.alpha_contact,
        "coef_contact": model.coef_contact.tolist(),
        "intercept_contact": model.intercept_contact.tolist(),
        "degree_force": model.degree_force,
        "degree_contact": model.degree_contact,
        "radius_mm": model.radius_mm,
        "force_range_n": list(model.force_range_n),
        "samples": model.samples,
        "presses": model.presses,
        "heldout": dict(sorted(model.heldout.items())),
    }


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CalibrationFileError(f"{where} must be a finite number, not {value!r}")
    if positive and value <= 0:
        raise CalibrationFileError(f"{where} must be > 0, not {value!r}")
    return float(value)


def _vector(value: Any, n: int, where: str, *, positive: bool = False) -> FloatArray:
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} values" if isinstance(value, list) else type(value).__name__
        raise CalibrationFileError(f"{where} must be a list of {n} numbers (got {got})")
    return np.array([_number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(value)])


def _count(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise CalibrationFileError(f"{where} must be an integer >= 0, not {value!r}")
    return value


_REQUIRED = ("kind", "degree", "features", "mean", "scale", "alpha_force", "coef_force",
             "intercept_force", "alpha_contact", "coef_contact", "intercept_contact")


def check_learned_section(value: Any, *, where: str) -> None:
    """``CalibrationFileError`` naming ``where`` and the bad key unless ``value`` is a
    ``learned`` section this version can rebuild."""
    _parse(value, where=where)


def _parse(value: Any, *, where: str) -> LearnedModel:
    if not isinstance(value, Mapping):
        raise CalibrationFileError(f"{where} must be a mapping (the learned estimators)")
    for key in _REQUIRED:
        if key not in value:
            raise CalibrationFileError(f"{where} has no {key!r}; write it with fit-learned")
    if value["kind"] != KIND:
        raise CalibrationFileError(f"{where}.kind is {value['kind']!r}; this version reads "
                                   f"{KIND!r} models")
    degree = value["degree"]
    if isinstance(degree, bool) or not isinstance(degree, int) or not 1 <= degree <= MAX_DEGREE:
        raise CalibrationFileError(f"{where}.degree must be an integer in 1..{MAX_DEGREE}, "
                                   f"not {degree!r}")
    own = {}
    for key in ("degree_force", "degree_contact"):
        d = value.get(key, degree)
        if isinstance(d, bool) or not isinstance(d, int) or not 1 <= d <= degree:
            raise CalibrationFileError(f"{where}.{key} must be an integer in 1..{degree} (the "
                                       f"degree), not {d!r}")
        own[key] = d
    names = feature_names(degree)
    if value["features"] != names:
        raise CalibrationFileError(f"{where}.features are not the {len(names)} features of "
                                   f"degree {degree} ({names[0]} .. {names[-1]})")
    p = len(names)
    coef_contact = value["coef_contact"]
    if not isinstance(coef_contact, list) or len(coef_contact) != 3:
        raise CalibrationFileError(f"{where}.coef_contact must be 3 lists (x, y, z) of {p} "
                                   "numbers")
    radius = value.get("radius_mm", SKIN_RADIUS_MM)
    frange = value.get("force_range_n", [0.0, math.inf])
    if not isinstance(frange, list) or len(frange) != 2 or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)
            for v in frange):
        raise CalibrationFileError(f"{where}.force_range_n must be [least, greatest] (N)")
    held = value.get("heldout", {}) or {}
    if not isinstance(held, Mapping) or any(
            v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)))
            for v in held.values()):
        raise CalibrationFileError(f"{where}.heldout must map names to numbers")
    return LearnedModel(
        degree=degree,
        mean=_vector(value["mean"], p, f"{where}.mean"),
        scale=_vector(value["scale"], p, f"{where}.scale", positive=True),
        alpha_force=_number(value["alpha_force"], f"{where}.alpha_force", positive=True),
        coef_force=_vector(value["coef_force"], p, f"{where}.coef_force"),
        intercept_force=_number(value["intercept_force"], f"{where}.intercept_force"),
        alpha_contact=_number(value["alpha_contact"], f"{where}.alpha_contact", positive=True),
        coef_contact=np.stack([_vector(row, p, f"{where}.coef_contact[{i}]")
                               for i, row in enumerate(coef_contact)]),
        intercept_contact=_vector(value["intercept_contact"], 3, f"{where}.intercept_contact"),
        degree_force=own["degree_force"], degree_contact=own["degree_contact"],
        radius_mm=_number(radius, f"{where}.radius_mm", positive=True),
        force_range_n=(float(frange[0]), float(frange[1])),
        samples=_count(value.get("samples", 0), f"{where}.samples"),
        presses=_count(value.get("presses", 0), f"{where}.presses"),
        heldout={str(k): (None if v is None else float(v)) for k, v in held.items()},
    )


def model_from_section(section: Any, *, where: str = "learned") -> LearnedModel:
    """The model a ``learned`` section holds (predicts exactly as the fitted one).

    Raises:
        CalibrationFileError: A malformed section (names the key).
    """
    return _parse(section, where=where)
