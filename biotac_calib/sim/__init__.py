"""Simulation room: BioTac forward model, synthetic recordings with known truth, samples.

- ``model``: parameters + contact inputs + seed -> raw counts (``simulate_sensor``).
- ``coldstart``, ``probe``, ``grasp``: one scenario each, with its frozen parameters
  dataclass (``ColdstartParams``, ...) that owns the defaults; they write recordings + rig +
  truth files.
- ``streams``: topics, the recording writer, ``Synthesis`` / ``write_synthesis``, truth YAML;
  ``common``: pieces the scenarios share and the parameters' validation.
- ``synth``: ``synthesize``, the ``biotac-calib synth`` command's twin (dispatch table).
- ``scenarios``: the old single-module names, re-exported.
- ``builtin``: ``sample_recording(kind)``, the built-in samples the commands default to.
- ``serialize``: bulk ROS1/CDR serialization of fixed-layout messages.

See docs/model.md for the physics and its limits.
"""

from biotac_calib.sim.builtin import SAMPLE_KINDS, sample_recording

__all__ = ["SAMPLE_KINDS", "sample_recording"]
