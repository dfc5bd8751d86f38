"""``run_command``: the tail every job command shares, once.

Check the output targets (before anything is read), do the work (read, job, notes), say the
notes, write the outputs staged (a failed run leaves nothing behind), then print the summary
lines or one JSON object. A command says what differs: its outputs, its work, its writer.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from biotac_calib.options import ReadingOptions
from biotac_calib_cli._app import command_line, info, messages_read, print_notes, read_probe
from biotac_calib_cli._flags import saved_value


@dataclass(frozen=True)
class Out:
    """An output of a command.

    Attributes:
        flag: Its flag (how messages name it).
        path: Where it goes (None: not asked for).
        example: A file: an example name for the messages; None: a folder.
        run: The kind of run the folder holds (another kind is refused without --force).
        update: A file updated in place (a calibration: the existing one is copied first).
    """

    flag: str
    path: Path | None
    example: str | None = None
    run: str | None = None
    update: bool = False


@dataclass
class Done:
    """What a command's work made, for its writer and its printing.

    Attributes:
        run: The job's result.
        notes: What to tell the user (said before the outputs are written).
        base: The calibration the outputs merge into.
        provenance: The calibration's provenance.
        inputs: The probe inputs (``read_probe``) of a probe command.
    """

    run: Any
    notes: list[str] = field(default_factory=list)
    base: Any = None
    provenance: dict[str, Any] | None = None
    inputs: Any = None


@dataclass(frozen=True)
class Probe:
    """A probe command's inputs: the session, how to read it, its rig, the probed sensor (None:
    found from the data), the calibration whose alpha it uses, camera tags, and whether the
    job needs the rig and the F/T stream (the quality notes on it)."""

    recordings: list[Path] | None
    reading: ReadingOptions
    rig: Path | None = None
    sensor: str | None = None
    calibration: Path | None = None
    camera: Any = None
    ground_truth: bool = True


def probe_job(probe: Probe, opts: Any, job: Callable[[Any, Any, Any], Any]) -> Callable[[], Done]:
    """The work of a probe command: read the session and its side inputs, run
    ``job(recording, inputs, options)`` with the options of the probed sensor."""

    def work() -> Done:
        from biotac_calib.ingest.quality import quality_notes

        sensor = probe.sensor if probe.sensor is not None else saved_value("sensor")
        rec, inputs = read_probe(probe.recordings, probe.reading, rig=probe.rig, sensor=sensor,
                                 calibration=probe.calibration, camera=probe.camera,
                                 rig_needed=probe.ground_truth)
        resolved = inputs.for_sensor(opts)
        run = job(rec, inputs, resolved)
        notes = inputs.notes + run.notes() + quality_notes(rec, [inputs.sensor],
                                                           wrench=probe.ground_truth)
        return Done(run, notes, base=inputs.base, inputs=inputs,
                    provenance=inputs.provenance(command_line(), resolved))

    return work


def wrote(files: Sequence[Path]) -> str:
    return f"wrote: {', '.join(map(str, files))}"


def run_command(
    work: Callable[[], Done],
    write: Callable[[Done, dict[str, Path | None]], Any],
    outputs: Sequence[Out],
    *,
    inputs: Sequence[Any] = (),
    force: bool = False,
    calibration: tuple[str, str | None] | None = None,
    staged_in: Sequence[str] = (),
    json_out: bool = False,
    doc: Callable[[Done, list[Path], list[str]], Any] | None = None,
    lines: Callable[[Done], list[str]] | None = None,
    wrote_on_stderr: bool = True,
) -> Done:
    """Run a job command's shared tail; returns what the work made.

    Args:
        work: Reads and runs the job (after the targets are checked).
        write: Writes the outputs into their staged places (by flag; None: not asked for);
            returns a ``Written`` (its notes are said) or the files.
        outputs: The outputs, in the order their targets are checked.
        inputs: What the command reads (no output may be one of them).
        force: Write into a folder that holds another kind of run.
        calibration: (flag of the calibration file, flag of the run folder or None): the file
            must be a calibration if it exists, the folder creatable.
        staged_in: The flags in the order they are staged (default ``outputs``' order).
        json_out: Print one JSON object: ``doc(done, files, notes said)`` (default the run's
            ``json_summary`` with the notes); else ``lines(done)`` (default its
            ``summary_lines``) and the files written.
        wrote_on_stderr: With ``json_out``, say the files written on stderr.
    """
    from biotac_calib.core.files import StagedOutputs, check_targets

    check_targets(*((o.flag, o.path, o.example) for o in outputs), inputs=inputs,
                  runs={o.flag: o.run for o in outputs if o.run}, force=force)
    by_flag = {o.flag: o for o in outputs}
    assert not staged_in or sorted(staged_in) == sorted(by_flag), staged_in
    if calibration is not None:
        from biotac_calib.calibration import check_calibration_target

        file_flag, folder_flag = calibration
        check_calibration_target(by_flag[file_flag].path or Path(),
                                 folder=by_flag[folder_flag].path if folder_flag else None,
                                 names=(file_flag, folder_flag or file_flag))
    done = work()
    said = print_notes(done.notes)
    with StagedOutputs() as staged:
        places = {flag: _stage(staged, by_flag[flag]) for flag in (staged_in or by_flag)}
        written = write(done, places)
        files = staged.commit_all(getattr(written, "files", written))
    print_notes(list(getattr(written, "notes", [])))
    if json_out:
        obj = doc(done, files, said) if doc is not None else {
            **done.run.json_summary(outputs=files), "notes": said}
        obj.setdefault("messages", messages_read())
        print(json.dumps(obj, indent=2, sort_keys=True))
        if wrote_on_stderr:
            info(wrote(files))
    else:
        print("\n".join([*(lines(done) if lines is not None else done.run.summary_lines()),
                         wrote(files)]))
    return done


def _stage(staged: Any, out: Out) -> Path | None:
    if out.path is None:
        return None
    if out.example is None:
        return Path(staged.folder(out.path, option=out.flag))
    return Path(staged.file(out.path, option=out.flag, example=out.example,
                            copy_existing=out.update))
