"""Simulation room: BioTac forward model, synthetic recordings with known truth, samples.

- ``model``: parameters + contact inputs + seed -> raw counts (``simulate_sensor``).
- ``scenarios``: ``coldstart``, ``probe``, ``grasp`` write recordings + rig + truth files;
  ``synthesize`` is the ``biotac-calib synth`` command's twin.
- ``builtin``: ``sample_recording(kind)``, the built-in samples the commands default to.
- ``serialize``: bulk ROS1/CDR serialization of fixed-layout messages.

See docs/model.md for the physics and its limits.
"""

from biotac_calib.sim.builtin import SAMPLE_KINDS, sample_recording

__all__ = ["SAMPLE_KINDS", "sample_recording"]
