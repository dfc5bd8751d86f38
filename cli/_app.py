"""The Typer app object and what every command shares. Imports here must stay light."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

if TYPE_CHECKING:
    from biotac_calib.options import ReadingOptions

app = typer.Typer(
    name="biotac-calib",
    help="Calibrate SynTouch BioTac tactile sensors from ROS recordings.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)

STATE: dict[str, Any] = {"debug": False, "strict": False, "argv": []}

INPUT, METHOD, OUTPUT = "Input", "Method", "Output"
"""Help panels of the options."""

PARAM_FLAGS = {
    "sensor_id": "--sensor", "sensors": "--sensor", "msg_dirs": "--msg-dir",
    "tactile_topics": "--tactile-topic", "min_force_n": "--min-force",
    "max_offset_mm": "--max-offset", "reset_at_s": "--reset-at", "stages": "--stage",
    "tag_size_m": "--tag-size", "camera_info_topic": "--camera-info", "family": "--tag-family",
    "calibration": "--calibration", "rig": "--rig", "max_force_n": "--max-force",
    "degrees": "--degree", "ridge_alphas": "--ridge-alpha",
    "output": "-o", "export_lab": "--export-lab", "target_force_n": "--target-force",
    "duration_s": "--duration", "release_at_s": "--release-at",
}
"""Library parameter names whose flag is not ``--`` + the name with dashes."""


def flag_of(parameter: str) -> str:
    """The command-line flag of a library parameter (``min_force_n`` -> ``--min-force``)."""
    return PARAM_FLAGS.get(parameter, "--" + parameter.replace("_", "-"))


def flags_in(message: str) -> str:
    """A library message with its backticked parameter names as flags."""
    import re

    return re.sub(r"`([A-Za-z_][A-Za-z0-9_]*)`", lambda m: flag_of(m.group(1)), message)


def command_line() -> list[str]:
    """The command as the user ran it (the arguments given to ``main``)."""
    return ["biotac-calib", *STATE["argv"]]

RecordingArg = Annotated[
    list[Path] | None,
    typer.Argument(help="Recording(s): ROS1 .bag (split bags merged), ROS2 bag folder, .mcap or .db3.",
                   metavar="RECORDING..."),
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
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.", metavar="")] = False,
    strict: Annotated[bool, typer.Option(
        "--strict", help="Fail (exit 1) instead of skipping any damaged message or sample.",
        metavar="")] = False,
    version: Annotated[
        bool,
        typer.Option("--version", callback=version_callback, is_eager=True,
                     help="Print the version.", metavar=""),
    ] = False,
) -> None:
    """Calibrate SynTouch BioTac tactile sensors from ROS recordings."""
    STATE["debug"] = debug
    STATE["strict"] = strict


# Options of every command that scores or fits against the probe rig.
RigOpt = Annotated[Path | None, typer.Option(
    "--rig", help="Rig file (default <stem>.rig.yaml beside the recording).", metavar="FILE",
    rich_help_panel=INPUT)]
ProbeCalibrationOpt = Annotated[Path | None, typer.Option(
    "--calibration", help="Calibration file: temperature alpha of the sensor; its other "
                          "sections are kept in the output.", metavar="FILE",
    rich_help_panel=INPUT)]
ProbedSensorOpt = Annotated[str | None, typer.Option(
    "--sensor", help="The probed BioTac (default: ff, the recording's only one, or the one in "
                     "contact while the F/T sensor is pressed).", metavar="ID",
    rich_help_panel=METHOD)]
MaxOffsetOpt = Annotated[float, typer.Option(
    "--max-offset", help="Drop samples whose tip is farther off the skin (mm).",
    metavar="FLOAT", rich_help_panel=METHOD)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object.", metavar="",
                                       rich_help_panel=OUTPUT)]
RunForceOpt = Annotated[bool, typer.Option(
    "--force", help="Write the run into a folder that holds another kind of run.", metavar="",
    rich_help_panel=OUTPUT)]
OutputFolderOpt = Annotated[Path, typer.Option("-o", "--output", help="Output folder.",
                                               metavar="DIR", rich_help_panel=OUTPUT)]
OutputCalibrationOpt = Annotated[Path, typer.Option(
    "-o", "--output", help="Calibration file to write or update (other sections are kept).",
    metavar="FILE", rich_help_panel=OUTPUT)]


def examples(*lines: str) -> str:
    """A command's epilog: example invocations."""
    return "Examples:\n\n" + "\n\n".join(f"  $ {line}" for line in lines)


def print_notes(notes: list[str]) -> list[str]:
    """Say each note on stderr, with flags for parameter names; returns them as said (for the
    ``notes`` of ``--json``)."""
    said = [flags_in(n) for n in notes]
    for note in said:
        info(note)
    return said


def recording_paths(recordings: list[Path] | None, *, default: str | None = None) -> list[Path]:
    """The recordings given, or the built-in sample ``default`` (said on stderr).

    The built-in samples stand in only when no recording is given at all.
    """
    from biotac_calib.core.errors import UsageError

    paths = list(recordings or [])
    if paths:
        return paths
    if default is None:
        raise UsageError("no recording given: pass a .bag, .mcap, .db3 file or ROS2 bag folder")
    from biotac_calib.sim.builtin import sample_recording

    path = sample_recording(default)
    info(f"no recording given: using the built-in sample {path}")
    return [path]


def read_probe(
    recordings: list[Path] | None,
    reading: ReadingOptions,
    *,
    rig: Path | None,
    sensor: str | None,
    calibration: Path | None = None,
    camera: Any = None,
    rig_needed: bool = True,
) -> tuple[Any, Any]:
    """A probe session and its side inputs, for every command that fits or scores against the
    rig: (recording, ``inputs.ProbeInputs``).

    The rig (given, or beside the recording) is loaded before the recording is read, so a bad
    rig costs nothing; with ``rig_needed`` False only a rig given explicitly is read. The notes
    (rig beside the recording, no alpha, camera tags) are in ``ProbeInputs.notes``.
    """
    import dataclasses

    from biotac_calib.jobs.probe_inputs import probe_inputs, rig_for
    from biotac_calib.options import options_dict

    paths = recording_paths(recordings, default="probe")
    rig_obj, rig_path, notes = (rig_for(rig, paths[0]) if rig_needed or rig is not None
                                else (None, None, []))
    rec = read(paths, reading)
    inputs = probe_inputs(rec, sensor=sensor, rig=rig_obj, rig_path=rig_path,
                          calibration=calibration, camera=camera, reading=reading.input_entry(
                              camera=None if camera is None else options_dict(camera)))
    return rec, dataclasses.replace(inputs, notes=notes + inputs.notes)


def read(
    recordings: list[Path] | None,
    reading: ReadingOptions,
    *,
    default: str | None = None,
    require_tactile: bool = True,
) -> Any:
    """Read the recording(s) a command was given, or the built-in sample ``default``.

    The warnings go to stderr, and when the command succeeds one line with the messages read,
    used and skipped; with ``--strict`` anything skipped is an error instead.
    """
    from biotac_calib.ingest import read_recording

    paths = recording_paths(recordings, default=default)
    rec = read_recording(paths, **reading.read_arguments(), require_tactile=require_tactile,
                         strict=bool(STATE["strict"]))
    for warning in rec.warnings:
        info(f"warning: {flags_in(warning)}")
    # said when the command has done its work: a failed run's stderr stays its one error line
    after_success(rec.counts.line())
    read_counts = STATE.setdefault("messages", [])
    assert isinstance(read_counts, list)
    read_counts.append(message_counts(rec))
    return rec


def messages_read() -> dict[str, Any]:
    """The ``messages`` entry of a command's ``--json``: the counts of the one recording it
    read (read, used, skipped by reason, samples left out), or {} without a recording."""
    counts = STATE.get("messages") or []
    assert isinstance(counts, list)
    return dict(counts[-1]) if counts else {}


def after_success(line: str) -> None:
    """A stderr line printed once the command succeeded (``main`` prints them)."""
    pending = STATE.setdefault("after", [])
    assert isinstance(pending, list)
    pending.append(line)


def message_counts(rec: Any) -> dict[str, Any]:
    """The ``messages`` entry of a command's ``--json``: read, used, skipped (by reason) and
    samples left out (by sensor and reason)."""
    return dict(rec.counts.as_dict())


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


def _style(cell: str) -> str:
    """Colour of a table cell on a terminal: what got worse or needs attention in red."""
    if cell.endswith(" worse") or cell == "attention":
        return "red"
    return "green" if cell == "pass" else ""


def print_table(header: list[str], rows: list[list[str]], *, fold_from: int = 2) -> None:
    """A rich table on a terminal; aligned plain text otherwise (logs, pipes, CI)."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    console = Console()
    if not console.is_terminal:
        widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
        for r in [header, *rows]:
            print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        return
    table = Table()
    for i, name in enumerate(header):
        # keys whole (what a user greps for); run names folded, never cut to one same prefix
        table.add_column(name, no_wrap=i < fold_from, overflow="fold")
    for r in rows:
        # Text, not markup: a key or unit holding [brackets] prints as it is
        table.add_row(*(Text(c, style=_style(c)) for c in r))
    console.print(table)
