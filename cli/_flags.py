"""Flags that many commands share, declared once: the five reading flags (``reading_options``)
and ``--options FILE`` (``options_file``); ``options`` builds a command's options class from
its flags over the options of the run that ``--options`` gave back.

Both decorators add their parameters to the command's signature (after its own, so ``--help``
lists them last in their panel) and hand the command what they stand for instead: a
``ReadingOptions`` as its ``reading`` parameter, the saved options to ``options``.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from biotac_calib.options import ReadingOptions
from biotac_calib_cli._app import INPUT, STATE

F = TypeVar("F", bound=Callable[..., Any])

READING_FLAGS: dict[str, tuple[Any, Any]] = {
    "msg_dir": (Annotated[list[Path] | None, typer.Option(
        "--msg-dir", help="Folder of extra .msg definitions (package/msg/Name.msg).",
        metavar="DIR", rich_help_panel=INPUT)], None),
    "time_source": (Annotated[str, typer.Option(
        "--time-source", help="header (message stamps) or log (bag receive time).",
        metavar="header|log", rich_help_panel=INPUT)], ReadingOptions.time_source),
    "tactile_topic": (Annotated[list[str] | None, typer.Option(
        "--tactile-topic", help="BioTac topic(s) to read (default: every BioTac topic).",
        metavar="TOPIC", rich_help_panel=INPUT)], None),
    "wrench_topic": (Annotated[str | None, typer.Option(
        "--wrench-topic", help="WrenchStamped topic (default /wireless_ft/wrench_3).",
        metavar="TOPIC", rich_help_panel=INPUT)], None),
    "tag_topic": (Annotated[str | None, typer.Option(
        "--tag-topic", help="AprilTag detections or /tf topic (default /tag_detections).",
        metavar="TOPIC", rich_help_panel=INPUT)], None),
}
"""The five reading flags: parameter name -> (annotation, default)."""

OptionsFileOpt = Annotated[Path | None, typer.Option(
    "--options", help="A run's options.yaml (or its folder) as the defaults; flags given win.",
    metavar="FILE", rich_help_panel=INPUT)]

COMMAND_LINE_SOURCES = ("COMMANDLINE", "ENVIRONMENT", "PROMPT")
"""Where a parameter's value comes from when the user gave it (click's ``ParameterSource``)."""


def _with_parameters(fn: Callable[..., Any], added: list[inspect.Parameter],
                     take: Callable[[dict[str, Any]], dict[str, Any]], *,
                     replaces: str | None = None) -> Callable[..., Any]:
    """``fn`` with the parameters ``added`` to its signature (and ``replaces`` taken out);
    ``take`` turns the keyword arguments Typer passes into ``fn``'s."""
    hints = typing.get_type_hints(fn, include_extras=True)
    own = [p.replace(annotation=hints.get(p.name, p.annotation))
           for p in inspect.signature(fn).parameters.values() if p.name != replaces]

    @functools.wraps(fn)
    def command(**kwargs: Any) -> Any:
        return fn(**take(kwargs))

    params = [*own, *added]
    command.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
    command.__annotations__ = {p.name: p.annotation for p in params}
    return command


def flag_group(target: str, flags: Mapping[str, tuple[Any, Any]],
               build: Callable[..., Any]) -> Callable[[F], F]:
    """Add ``flags`` (parameter name -> (annotation, default)) to a command, which gets
    ``build(**their values)`` as its parameter ``target`` instead."""

    def take(kwargs: dict[str, Any]) -> dict[str, Any]:
        kwargs[target] = build(**{n: kwargs.pop(n) for n in flags})
        return kwargs

    def decorate(fn: F) -> F:
        added = [inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY, default=default,
                                   annotation=annotation)
                 for n, (annotation, default) in flags.items()]
        return typing.cast(F, _with_parameters(fn, added, take, replaces=target))

    return decorate


def _reading(msg_dir: list[Path] | None, time_source: str, tactile_topic: list[str] | None,
             wrench_topic: str | None = None, tag_topic: str | None = None) -> ReadingOptions:
    return ReadingOptions(msg_dirs=tuple(msg_dir or ()), time_source=time_source,
                          tactile_topics=tuple(tactile_topic or ()), wrench_topic=wrench_topic,
                          tag_topic=tag_topic)


def reading_options(*, wrench: bool = True) -> Callable[[F], F]:
    """Add the reading flags (without ``wrench``: all but --wrench-topic and --tag-topic) to a
    command, which gets them as ``reading: ReadingOptions``."""
    return flag_group("reading", {n: flag for n, flag in READING_FLAGS.items()
                                  if wrench or n not in ("wrench_topic", "tag_topic")}, _reading)


@dataclass(frozen=True)
class SavedOptions:
    """The options ``--options`` gave back, and of which kind of run."""

    kind: str
    options: Mapping[str, Any]
    path: Path


def options_file(kind: str) -> Callable[[F], F]:
    """Add ``--options FILE`` to the command whose runs are of ``kind``: the file's options
    stand in for the defaults of the options ``options`` builds."""

    def take(kwargs: dict[str, Any]) -> dict[str, Any]:
        from biotac_calib.options import load_saved_options, saved_options_path

        path = kwargs.pop("options_file")
        STATE["ctx"] = kwargs.pop("ctx")
        STATE["saved"] = None if path is None else SavedOptions(
            kind, load_saved_options(path, kind=kind), saved_options_path(path))
        return kwargs

    def decorate(fn: F) -> F:
        added = [inspect.Parameter("options_file", inspect.Parameter.KEYWORD_ONLY, default=None,
                                   annotation=OptionsFileOpt),
                 inspect.Parameter("ctx", inspect.Parameter.KEYWORD_ONLY,
                                   annotation=typer.Context)]
        return typing.cast(F, _with_parameters(fn, added, take))

    return decorate


def _saved_for(cls: type) -> SavedOptions | None:
    from biotac_calib.options import SAVED_OPTIONS

    saved = STATE.get("saved")
    return saved if isinstance(saved, SavedOptions) and SAVED_OPTIONS[saved.kind] is cls else None


def given_here(name: str) -> bool:
    """Whether the user gave the command's parameter ``name`` (not its default)."""
    ctx = STATE["ctx"]
    assert name in ctx.params, name
    source = ctx.get_parameter_source(name)
    return source is not None and source.name in COMMAND_LINE_SOURCES


def options(cls: Any, /, *, given_by: Mapping[str, str | tuple[str, ...]] | None = None,
            **values: Any) -> Any:
    """A library options object from flag values, by field name (its own checks raise
    OptionError, which ``main`` prints with the flags' names).

    With ``--options FILE`` the file's options are the defaults: a field takes the flag's value
    only when the user gave the flag, its parameter of the same name or those ``given_by``
    names.
    """
    saved = _saved_for(cls)
    if saved is None:
        return cls(**values)
    from biotac_calib.options import options_over_saved

    def given(name: str) -> bool:
        params = (given_by or {}).get(name, name)
        return any(given_here(p) for p in ((params,) if isinstance(params, str) else params))

    return options_over_saved(cls, saved.options, {k: v for k, v in values.items() if given(k)},
                              source=saved.path)


def saved_value(name: str) -> Any:
    """The value of option ``name`` in the file ``--options`` gave (None: none given, or not
    in it)."""
    saved = STATE.get("saved")
    return saved.options.get(name) if isinstance(saved, SavedOptions) else None
