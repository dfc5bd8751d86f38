"""Compatibility only: the ground-truth tests live in tests/groundtruth/ and
tests/ingest/test_camera_tags.py, their helpers in builders.py.

tests/test_sweep.py still imports the camera-recording helpers from here; delete this file once
it imports them from ``builders``.
"""

from builders import camera_rig, write_camera_recording

__all__ = ["camera_rig", "write_camera_recording"]
