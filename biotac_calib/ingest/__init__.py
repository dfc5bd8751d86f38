"""Ingest: ROS1/ROS2 recordings in, typed columnar arrays out. Only this room touches bags."""

from biotac_calib.ingest.reader import read_recording
from biotac_calib.ingest.recording import (
    FINGERS,
    Recording,
    SensorStream,
    SourceFile,
    TagPoses,
    TopicInfo,
    Wrench,
)

__all__ = [
    "FINGERS",
    "Recording",
    "SensorStream",
    "SourceFile",
    "TagPoses",
    "TopicInfo",
    "Wrench",
    "read_recording",
]
