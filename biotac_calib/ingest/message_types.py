"""Message definitions: the shipped fallbacks, ``msg_dirs`` folders, typestores.

Recordings normally embed their definitions (ROS1 connection headers, mcap schemas) and
those win; the shipped ones serve recordings that have none (many sqlite3 bags).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from biotac_calib.core.errors import MessageDefinitionError, param

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

BIOTAC_ALL = "sr_robot_msgs/msg/BiotacAll"
BIOTAC = "sr_robot_msgs/msg/Biotac"
BIOTAC_HAND = "biotac_sensors/msg/BioTacHand"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
APRILTAGS_ARRAY = "apriltags_ros/msg/AprilTagDetectionArray"
APRILTAG_ARRAY = "apriltag_ros/msg/AprilTagDetectionArray"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"

BIOTAC_VARIANTS = ("current", "2015", "2011")
"""Released ``sr_robot_msgs/Biotac`` layouts: 2019+ (with ``int16[] pac``), 2015, 2011."""


def _msg_text(filename: str) -> str:
    return resources.files("biotac_calib.ingest.msgdefs").joinpath(filename).read_text("utf-8")


def shipped_definitions(*, variant: str = "current") -> dict[str, object]:
    """Typesdict of every shipped definition, with the chosen ``sr_robot_msgs/Biotac`` variant.

    Args:
        variant: One of ``BIOTAC_VARIANTS``.

    Returns:
        Types for ``Typestore.register``.
    """
    from rosbags.typesys import get_types_from_msg

    if variant not in BIOTAC_VARIANTS:
        raise ValueError(f"unknown Biotac variant {variant!r}; choose one of {BIOTAC_VARIANTS}")
    folder = resources.files("biotac_calib.ingest.msgdefs")
    types: dict[str, object] = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        name = entry.name
        if not name.endswith(".msg") or name.count(".") != 1:
            continue
        pkg, msg = name[: -len(".msg")].split("__")
        text = entry.read_text("utf-8")
        if (pkg, msg) == ("sr_robot_msgs", "Biotac") and variant != "current":
            text = _msg_text(f"sr_robot_msgs__Biotac.{variant}.msg")
        types.update(get_types_from_msg(text, f"{pkg}/msg/{msg}"))
    return types


def load_msg_dir(folder: Path) -> dict[str, object]:
    """Typesdict of the ``.msg`` files under ``folder``.

    Accepted layouts: ``<pkg>/msg/<Name>.msg`` (a ROS package tree) and flat
    ``<pkg>__<Name>.msg``.

    Raises:
        MessageDefinitionError: The folder is missing or a file does not parse.
    """
    from rosbags.typesys import get_types_from_msg

    if not folder.is_dir():
        raise MessageDefinitionError(f"{param('msg_dirs')} {folder} is not a folder")
    types: dict[str, object] = {}
    for path in sorted(folder.rglob("*.msg")):
        if "__" in path.stem:
            pkg, name = path.stem.split("__", 1)
        elif path.parent.name == "msg":
            pkg, name = path.parent.parent.name, path.stem
        else:
            raise MessageDefinitionError(
                f"cannot tell the package of {path}: use <pkg>/msg/{path.name} or <pkg>__{path.name}"
            )
        try:
            types.update(get_types_from_msg(path.read_text("utf-8"), f"{pkg}/msg/{name}"))
        except Exception as exc:  # rosbags raises its own parse errors
            raise MessageDefinitionError(f"cannot parse {path}: {exc}") from None
    if not types:
        raise MessageDefinitionError(f"{param('msg_dirs')} {folder} holds no .msg files")
    return types


def make_typestore(
    *, ros2: bool = True, variant: str = "current", msg_dirs: tuple[Path, ...] = ()
) -> Typestore:
    """A rosbags typestore with the standard ROS types, the shipped ones and ``msg_dirs``.

    Args:
        ros2: ROS 2 (Humble) base store, else ROS 1 (Noetic).
        variant: ``sr_robot_msgs/Biotac`` variant, see ``BIOTAC_VARIANTS``.
        msg_dirs: Extra definition folders; they override the shipped ones.
    """
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    types = shipped_definitions(variant=variant)
    for folder in msg_dirs:
        types.update(load_msg_dir(folder))
    store.register(types)  # type: ignore[arg-type]
    return store
