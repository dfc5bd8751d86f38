"""Fits of calibration parameters: temperature coefficients, contact exponent, transfer functions.

Each fit lives in its own module (``biotac_calib.fit.temperature_fit``, ``biotac_calib.fit.exponent``,
...); import from there.
"""
