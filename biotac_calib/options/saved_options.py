"""A run's ``options.yaml`` read back as the defaults of a new run (``--options FILE``).

Every run folder holds ``options.yaml`` (``{kind, tool, version, options}``, written by
``core.saved_runs.save_run``): the job's resolved options, every default included. Given back,
its ``options`` mapping stands in for the options class's defaults and the values the caller
chose explicitly win, as kiss-icp's ``--config`` does with the config it saved.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from biotac_calib.core.errors import RecordingError, UsageError
from biotac_calib.options.report_options import ReportOptions
from biotac_calib.options.step_options import (
    ElectrodeOptions,
    EvaluateOptions,
    LearnedOptions,
    PdcOptions,
    ReplayGraspOptions,
    ReplayOptions,
    SimulateGraspOptions,
    SweepOptions,
    TemperatureOptions,
    options_from_dict,
)

OptionsT = TypeVar("OptionsT")

SAVED_OPTIONS: dict[str, type] = {
    "temperature": TemperatureOptions, "replay": ReplayOptions, "sweep": SweepOptions,
    "electrodes": ElectrodeOptions, "pdc": PdcOptions, "learned": LearnedOptions,
    "evaluate": EvaluateOptions, "simulate-grasp": SimulateGraspOptions,
    "replay-grasp": ReplayGraspOptions, "report": ReportOptions,
}
"""The options class of each kind of run (the ``kind`` of its ``options.yaml``)."""

DERIVED: dict[str, tuple[str, ...]] = {"report": ("steps",)}
"""Entries of a kind's ``options.yaml`` that are derived from its options, not options
(a report's steps' options, ``ReportOptions.resolved``)."""

OPTIONS_NAME = "options.yaml"


def saved_options_path(path: Path) -> Path:
    """The ``options.yaml`` meant by ``path``: itself, or the one in a run folder."""
    return path / OPTIONS_NAME if path.is_dir() else path


def load_saved_options(path: Path, *, kind: str) -> dict[str, Any]:
    """The options of a run's ``options.yaml`` (``path`` may be the run folder holding it),
    derived entries left out.

    Raises:
        RecordingError: A missing or unreadable file, or no options mapping in it.
        UsageError: The options of another kind of run.
    """
    import yaml

    from biotac_calib.core.yamlio import load_yaml, yaml_error_text

    file = saved_options_path(path)
    way_out = f"give the {OPTIONS_NAME} of a run folder a biotac-calib command wrote"
    if not file.is_file():
        raise RecordingError(f"{file} {'is not a regular file' if file.exists() else 'does not exist'}"
                             f"; {way_out}")
    try:
        doc = load_yaml(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordingError(f"{file} cannot be read ({exc.strerror or exc}); {way_out}") from None
    except UnicodeDecodeError:
        raise RecordingError(f"{file} is not a text (YAML) file; {way_out}") from None
    except yaml.YAMLError as exc:
        raise RecordingError(f"{file}{yaml_error_text(exc, way_out=way_out)}") from None
    if not isinstance(doc, Mapping) or not isinstance(doc.get("options"), Mapping):
        raise RecordingError(f"{file} holds no options mapping (kind, version, options); "
                             f"{way_out}")
    found = doc.get("kind")
    if found != kind:
        raise UsageError(f"{file} holds the options of a {found!r} run, not of a {kind!r} run; "
                         f"give the {OPTIONS_NAME} of a {kind} run")
    derived = DERIVED.get(kind, ())
    return {str(k): v for k, v in doc["options"].items() if k not in derived}


def options_over_saved(cls: type[OptionsT], saved: Mapping[str, Any], given: Mapping[str, Any],
                       *, source: Path) -> OptionsT:
    """``cls`` from the ``saved`` options (``load_saved_options``) with the ``given`` values
    over them; a field in neither takes the class's default.

    Raises:
        UsageError: A saved entry that is no field of ``cls`` (names ``source``).
        OptionError: A value the options class refuses.
    """
    fields = getattr(cls, "__dataclass_fields__", {})
    unknown = sorted(set(saved) - set(fields))
    if unknown:
        raise UsageError(f"{source}: {unknown[0]!r} is not an option of {cls.__name__}; give "
                         f"the {OPTIONS_NAME} of a run of this command")
    return options_from_dict(cls, {**saved, **given})
