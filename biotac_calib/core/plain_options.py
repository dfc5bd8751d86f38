"""Frozen options dataclasses as plain data and back (``options.yaml``, the provenance)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

from biotac_calib.core.errors import OptionError

OptionsT = TypeVar("OptionsT")


def options_dict(options: Any) -> dict[str, Any]:
    """A frozen options dataclass as plain data (tuples as lists, nested options as mappings)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(options):
        out[f.name] = _plain_option(getattr(options, f.name))
    return out


def _plain_option(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return options_dict(value)
    if isinstance(value, (tuple, list)):
        return [_plain_option(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def options_from_dict(cls: type[OptionsT], data: Mapping[str, Any]) -> OptionsT:
    """Build ``cls`` from ``options_dict`` output; unknown keys are refused, lists become tuples.

    Raises:
        OptionError: An unknown key, or a value the options class refuses.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise OptionError(unknown[0], f"is not an option of {cls.__name__}")
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        kwargs[name] = tuple(value) if isinstance(value, list) else value
    return cls(**kwargs)
