"""The one protocol of every result a command prints: its text, its JSON, its notes and the
calibration sections it writes.

Every job's result (the ``SavedRun`` classes, and ``compare``'s ``CompareResult``) has

- ``summary_lines()``: the text the command prints without ``--json``;
- ``json_summary()``: the object it prints with ``--json`` (a command may pass keywords of
  its own, such as the files it wrote);
- ``notes``: what the user should be told (a method of the result, or for a result that
  takes its notes from the job that made it, a field: ``result_notes`` reads either);
- ``calibration_sections()``: ``{sensor_id: {section_name: section}}``, the sections the
  result puts into a calibration file (empty for a result that writes none).

The names results had before (``.summary``, ``.metrics``, ``to_json()``) still work.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Result(Protocol):
    """What every result gives (see the module docstring)."""

    def summary_lines(self) -> list[str]:
        """The text the command prints, one line per item."""

    def json_summary(self) -> dict[str, Any]:
        """The ``--json`` object."""

    @property
    def notes(self) -> list[str] | Callable[[], list[str]]:
        """What to tell the user: a list, or a method that returns it (``result_notes``)."""

    def calibration_sections(self) -> dict[str, dict[str, Any]]:
        """``{sensor_id: {section_name: section}}`` (empty: no section)."""


def result_notes(result: Result) -> list[str]:
    """A result's notes, whether it keeps them in a field or computes them."""
    notes = result.notes
    return list(notes() if callable(notes) else notes)
