"""Flags that many commands share, declared once: the five reading flags (``reading_options``);
``options`` builds a command's options class from its flags.

A flag group adds its parameters to the command's signature (after its own, so ``--help``
lists them last in their panel) and hands the command what they stand for instead: a
``ReadingOptions`` as its ``reading`` parameter.
"""

from __future__ import annotations

import functools
import inspect
import typing
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from biotac_calib.options import ReadingOptions
from biotac_calib_cli._app import INPUT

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


def options(cls: Any, /, **values: Any) -> Any:
    """A library options object from flag values, by field name (its own checks raise
    OptionError, which ``main`` prints with the flags' names)."""
    return cls(**values)
