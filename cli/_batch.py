"""Batch runs: one command over many recordings, in worker processes.

``batch_recordings(ext)`` adds ``--each`` and ``--jobs N`` to a command. It runs as a batch
when ``--each`` is given (each RECORDING is its own recording, not a part of one split bag) or
when a RECORDING is a folder of recordings, not itself a ROS 2 bag (every recording in it,
sorted by name).
Each recording then runs the command's own single-recording form (the same code, so a batch
gives what the recordings give one by one), its ``-o`` taken as a folder (or a template with
``{stem}``): the output of ``rec.bag`` is ``DIR/rec<ext>``. A failed recording is reported
with its name and its error line while the others complete; the batch exits 1 at the end
with a summary of which failed. With ``--json`` it prints one object, the recordings' own
objects in input order.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from biotac_calib_cli._app import INPUT, METHOD, STATE
from biotac_calib_cli._flags import _with_parameters

F = TypeVar("F", bound=Callable[..., Any])

RECORDING_SUFFIXES = (".bag", ".mcap", ".db3")
MAX_JOBS = 4

EachOpt = Annotated[bool, typer.Option(
    "--each", help="A batch: each RECORDING is its own recording (a folder: every recording "
                   "in it), its outputs named after it under -o DIR.", metavar="",
    rich_help_panel=INPUT)]
JobsOpt = Annotated[int, typer.Option(
    "--jobs", help="Worker processes of a batch (0: one per CPU, at most 4).", metavar="N",
    rich_help_panel=METHOD)]


def recordings_in(folder: Path) -> list[Path]:
    """The recordings in a folder that is not itself a ROS 2 bag: files with a recording's
    suffix and ROS 2 bag folders, sorted by name (a bag's split parts stay one each)."""
    out = []
    for p in sorted(folder.iterdir()):
        bag = p.is_file() and p.suffix.lower() in RECORDING_SUFFIXES
        if bag or (p.is_dir() and (p / "metadata.yaml").is_file()):
            out.append(p)
    return out


def _is_batch_folder(p: Path) -> bool:
    """A folder of recordings (not itself a ROS 2 bag); an empty one is read as a bag (and
    refused as not one)."""
    return p.is_dir() and not (p / "metadata.yaml").is_file() and bool(recordings_in(p))


def batch_items(recordings: list[Path], each: bool) -> list[Path] | None:
    """The recordings of a batch, or None when the command runs once."""
    if not each and not any(_is_batch_folder(p) for p in recordings):
        return None
    items: list[Path] = []
    for p in recordings:
        items += recordings_in(p) if _is_batch_folder(p) else [p]
    return items


def _parse(ctx: Any) -> tuple[list[str], int | None, list[int]]:
    """The command's own arguments, the index of the ``-o`` value (None: not given) and the
    indices of the positional arguments."""
    args = list(STATE["argv"])
    args = args[1:] if args and args[0] == ctx.info_name else args
    takes_value = {o: not p.is_flag for p in ctx.command.params
                   if p.param_type_name == "option" for o in (*p.opts, *p.secondary_opts)}
    out_at, positional = None, []
    i = 0
    while i < len(args):
        tok = args[i]
        if tok.startswith("-") and tok != "-":
            name = tok.split("=", 1)[0]
            if takes_value.get(name) and "=" not in tok:
                if name in ("-o", "--output"):
                    out_at = i + 1
                i += 2
                continue
        else:
            positional.append(i)
        i += 1
    return args, out_at, positional


def _argv_for(args: list[str], out_at: int | None, positional: list[int], recording: Path,
              ext: str, command: str) -> list[str]:
    drop = set(positional)
    own: list[str] = []
    i = 0
    while i < len(args):
        tok = args[i]
        if i in drop or tok == "--each":
            i += 1
            continue
        if tok == "--jobs":
            i += 2
            continue
        if tok.startswith("--jobs="):
            i += 1
            continue
        if i == out_at:
            stem = recording.name.split(".")[0] if recording.is_file() else recording.name
            target = tok.replace("{stem}", stem) if "{stem}" in tok else str(Path(tok) / (
                stem + ext))
            own.append(target)
        else:
            own.append(tok)
        i += 1
    return [command, str(recording), *own]


_TASKS: list[list[str]] = []


def _run_one(i: int) -> tuple[int, str, str]:
    from biotac_calib_cli.app import main

    saved = dict(STATE)  # the batch's own command runs on after this one (serial batches)
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(_TASKS[i])
    finally:
        STATE.clear()
        STATE.update(saved)
    return code, out.getvalue(), err.getvalue()


def _jobs(jobs: int) -> int:
    return jobs if jobs > 0 else max(1, min(MAX_JOBS, os.cpu_count() or 1))


def run_batch(argvs: list[list[str]], jobs: int) -> list[tuple[int, str, str]]:
    """Each argv through ``main``, in ``jobs`` forked workers; (code, stdout, stderr) each, in
    input order."""
    _TASKS[:] = argvs
    try:
        if jobs <= 1 or len(argvs) < 2:
            return [_run_one(i) for i in range(len(argvs))]
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(jobs, len(argvs)),
                                 mp_context=multiprocessing.get_context("fork")) as pool:
            return list(pool.map(_run_one, range(len(argvs))))
    finally:
        _TASKS.clear()


def _report(items: list[Path], results: list[tuple[int, str, str]], json_out: bool) -> int:
    failed = [(p, r) for p, r in zip(items, results, strict=True) if r[0] != 0]
    if json_out:
        docs = []
        for p, (code, out, err) in zip(items, results, strict=True):
            entry: dict[str, Any] = {"recording": str(p), "exit_code": code}
            try:
                entry["result"] = json.loads(out) if code == 0 else None
            except json.JSONDecodeError:
                entry["result"] = out
            if code != 0:
                entry["error"] = _error_line(err)
            docs.append(entry)
        print(json.dumps({"recordings": docs, "failed": [str(p) for p, _ in failed]},
                         indent=2, sort_keys=True))
    else:
        for p, (code, out, err) in zip(items, results, strict=True):
            print(f"== {p} ==")
            if out:
                print(out, end="" if out.endswith("\n") else "\n")
            if code != 0:
                print(f"failed: {_error_line(err)}")
    for p, (code, _, err) in zip(items, results, strict=True):
        for line in err.splitlines():
            if line.strip() and (code == 0 or not line.startswith("error: ")):
                print(f"{p.name}: {line}", file=sys.stderr)
    done = len(items) - len(failed)
    if failed:
        print(f"error: {done} of {len(items)} recordings done; failed: "
              + "; ".join(f"{p} ({_error_line(r[2])})" for p, r in failed), file=sys.stderr)
        return 1
    print(f"{done} of {len(items)} recordings done", file=sys.stderr)
    return 0


def _error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    return lines[-1][len("error: "):] if lines else (err.strip().splitlines() or ["failed"])[-1]


def batch_recordings(ext: str) -> Callable[[F], F]:
    """Add ``--each`` and ``--jobs`` to a command over ``recordings``; a batch runs the command
    once per recording (outputs ``DIR/<stem><ext>``), else the command runs as it is."""

    def take(kwargs: dict[str, Any]) -> dict[str, Any]:
        each, jobs, ctx = kwargs.pop("each"), kwargs.pop("jobs"), kwargs.pop("batch_ctx")
        # typer hands the context to one parameter: --options' own where the command has it
        ctx = ctx if ctx is not None else STATE.get("ctx")
        items = batch_items(list(kwargs.get("recordings") or []), each)
        if items is None:
            return kwargs
        from biotac_calib.core.errors import UsageError

        args, out_at, positional = _parse(ctx)
        if out_at is None and "-o" in {o for p in ctx.command.params for o in getattr(
                p, "opts", ())}:
            raise UsageError("a batch needs -o DIR: each recording's output goes into it, "
                             "named after the recording")
        argvs = [_argv_for(args, out_at, positional, p, ext, ctx.info_name or "") for p in items]
        code = _report(items, run_batch(argvs, _jobs(jobs)), "--json" in args)
        raise typer.Exit(code)

    def decorate(fn: F) -> F:
        import inspect

        added = [inspect.Parameter("each", inspect.Parameter.KEYWORD_ONLY, default=False,
                                   annotation=EachOpt),
                 inspect.Parameter("jobs", inspect.Parameter.KEYWORD_ONLY, default=0,
                                   annotation=JobsOpt),
                 inspect.Parameter("batch_ctx", inspect.Parameter.KEYWORD_ONLY,
                                   annotation=typer.Context)]
        return typing.cast(F, _with_parameters(fn, added, take))

    return decorate
