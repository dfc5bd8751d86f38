"""Files that travel beside a recording: ``<stem>.rig.yaml`` and ``<stem>.truth.yaml``.

Used for real recordings (a lab's rig file next to its bag) as much as for synthetic ones.
"""

from __future__ import annotations

from pathlib import Path


def recording_stem(path: Path | str) -> str:
    """A recording's name without its last suffix (a ROS2 bag folder keeps its name)."""
    p = Path(path)
    return p.name[: -len(p.suffix)] if p.suffix else p.name


def sidecar_paths(path: Path | str) -> tuple[Path, Path]:
    """``(<stem>.rig.yaml, <stem>.truth.yaml)`` beside a recording path."""
    p = Path(path)
    stem = recording_stem(p)
    return p.with_name(f"{stem}.rig.yaml"), p.with_name(f"{stem}.truth.yaml")


def rig_beside(recording: Path | str) -> Path | None:
    """The rig file beside ``recording`` if there is one."""
    rig = sidecar_paths(recording)[0]
    return rig if rig.is_file() else None
