"""How a command reads its recordings: the options every recording-reading command shares.

Frozen and checked like the jobs' options (no numpy): the time source, the topics and the
extra message definitions. They change a job's results as much as its own options do, so the
calibration's provenance keeps them under ``input`` (``input_entry``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biotac_calib.core.errors import OptionError

TIME_SOURCES = ("header", "log")
"""``header``: the messages' stamps (zero stamps fall back to the receive time); ``log``: the
bag's receive time."""


@dataclass(frozen=True)
class ReadingOptions:
    """Options of ``read_recording`` that the user chooses.

    Attributes:
        msg_dirs: Folders of extra ``.msg`` definitions (``package/msg/Name.msg``).
        time_source: ``header`` or ``log`` (``TIME_SOURCES``).
        tactile_topics: BioTac topics to read (empty: every topic of a BioTac type).
        wrench_topic: ``geometry_msgs/WrenchStamped`` topic (None: the default one).
        tag_topic: AprilTag detections or ``/tf`` topic (None: the default one).
    """

    msg_dirs: tuple[Path, ...] = ()
    time_source: str = "header"
    tactile_topics: tuple[str, ...] = ()
    wrench_topic: str | None = None
    tag_topic: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "msg_dirs", tuple(Path(d) for d in self.msg_dirs or ()))
        object.__setattr__(self, "tactile_topics",
                           tuple(str(t) for t in self.tactile_topics or ()))
        if self.time_source not in TIME_SOURCES:
            raise OptionError("time_source", f"must be header or log, not {self.time_source!r}")
        for name in ("wrench_topic", "tag_topic"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, str):
                raise OptionError(name, f"must be a topic name, not {value!r}")

    def read_arguments(self) -> dict[str, Any]:
        """The keyword arguments of ``read_recording`` these options stand for."""
        return {"tactile_topics": list(self.tactile_topics) or None,
                "wrench_topic": self.wrench_topic, "tag_topic": self.tag_topic,
                "time_source": self.time_source, "msg_dirs": self.msg_dirs}

    def input_entry(self, **extra: Any) -> dict[str, Any]:
        """The provenance's ``input`` entry: how the recordings were read, plain data, with
        ``extra`` entries (the camera tag options of a probe job) after them."""
        return {"msg_dirs": [str(p) for p in self.msg_dirs], "time_source": self.time_source,
                "tactile_topics": list(self.tactile_topics), "wrench_topic": self.wrench_topic,
                "tag_topic": self.tag_topic, **extra}
