"""The calibration file's sections: the only code that knows a section's keys (one module each)."""
