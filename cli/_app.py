"""The Typer app object and what every command shares. Imports here must stay light."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

app = typer.Typer(
    name="biotac-calib",
    help="Calibrate SynTouch BioTac tactile sensors from ROS recordings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

STATE: dict[str, bool] = {"debug": False}

RecordingArg = Annotated[
    list[Path] | None,
    typer.Argument(help="Recording(s): ROS1 .bag (split bags merged), ROS2 bag folder, .mcap or .db3."),
]
MsgDirOpt = Annotated[
    list[Path] | None,
    typer.Option("--msg-dir", help="Folder of extra .msg definitions (package/msg/Name.msg)."),
]
TimeSourceOpt = Annotated[
    str, typer.Option("--time-source", help="header (message stamps) or log (bag receive time).")
]


def info(message: str) -> None:
    """Print a note to stderr (stdout stays clean for --json)."""
    print(message, file=sys.stderr)


def version_callback(value: bool) -> None:
    if value:
        from biotac_calib import __version__

        print(f"biotac-calib {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
    version: Annotated[
        bool,
        typer.Option("--version", callback=version_callback, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Calibrate SynTouch BioTac tactile sensors from ROS recordings."""
    STATE["debug"] = debug


TactileTopicOpt = Annotated[
    list[str] | None,
    typer.Option("--tactile-topic", help="BioTac topic(s) to read (default: every BioTac topic)."),
]
WrenchTopicOpt = Annotated[
    str | None, typer.Option("--wrench-topic", help="WrenchStamped topic (default /wireless_ft/wrench_3).")
]
TagTopicOpt = Annotated[
    str | None,
    typer.Option("--tag-topic", help="AprilTag detections or /tf topic (default /tag_detections)."),
]


def read(
    recordings: list[Path] | None,
    *,
    msg_dir: list[Path] | None = None,
    time_source: str = "header",
    tactile_topic: list[str] | None = None,
    wrench_topic: str | None = None,
    tag_topic: str | None = None,
    default: str | None = None,
    require_tactile: bool = True,
) -> Any:
    """Read the recording(s) a command was given, or the built-in sample ``default``."""
    from biotac_calib.errors import UsageError
    from biotac_calib.ingest import read_recording

    paths = list(recordings or [])
    if not paths:
        if default is None:
            raise UsageError("no recording given: pass a .bag, .mcap, .db3 file or ROS2 bag folder")
        from biotac_calib.sim.builtin import sample_recording

        path = sample_recording(default)
        info(f"no recording given: using the built-in sample {path}")
        paths = [path]
    rec = read_recording(
        paths, tactile_topics=tactile_topic, wrench_topic=wrench_topic, tag_topic=tag_topic,
        time_source=time_source, msg_dirs=tuple(msg_dir or ()), require_tactile=require_tactile,
    )
    for warning in rec.warnings:
        info(f"warning: {warning}")
    return rec


def check_positive(**options: float) -> None:
    """UsageError for an option (``min_force=...`` is ``--min-force``) that is NaN, infinite
    or <= 0."""
    from biotac_calib.errors import UsageError

    for name, x in options.items():
        if not math.isfinite(x) or x <= 0:
            raise UsageError(f"--{name.replace('_', '-')} must be a finite number > 0, not {x:g}")


class Steps:
    """A rich progress bar on stderr for a command's long steps (silent when not a terminal).

    ``advance(name)`` is passed to library functions as their ``progress`` callback: the
    library says which step starts, only the command line draws.
    """

    def __init__(self, total: int, description: str) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        console = Console(stderr=True)
        self._progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                  TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                                  console=console, transient=True, disable=not console.is_terminal)
        self._task = self._progress.add_task(description, total=total)
        self._description = description
        self._started = False

    def __enter__(self) -> Steps:
        self._progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.stop()

    def advance(self, name: str) -> None:
        """Mark the previous step done and show ``name`` as the current one."""
        if self._started:
            self._progress.advance(self._task)
        self._started = True
        self._progress.update(self._task, description=f"{self._description}: {name}")
