"""The Typer app object and what every command shares. Imports here must stay light."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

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
