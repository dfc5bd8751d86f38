"""RUNTIME estimators (contact point, eq. 3.14, learned models) from a calibration: the public names."""

from biotac_calib.estimators.sensor_estimators import (
    _NAN3,
    KINDS,
    SECTIONS,
    FloatArray,
    ForceEstimator,
    IdwEstimator,
    Kind,
    LearnedEstimator,
)

__all__ = [
    "KINDS",
    "SECTIONS",
    "_NAN3",
    "FloatArray",
    "ForceEstimator",
    "IdwEstimator",
    "Kind",
    "LearnedEstimator",
]
