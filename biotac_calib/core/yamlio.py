"""YAML out: plain Python data and one dumper with fixed float precision (same data, same bytes).

Two float styles: ``float_digits`` significant digits (the calibration file), or with
``fixed_point`` that many decimals, trailing zeros dropped (the synthetic truth and rig files).
Non-finite floats are written the YAML way (``.nan``, ``.inf``, ``-.inf``).

YAML in: ``load_yaml``, PyYAML's safe loader made strict for files a user hands the tool
(calibration, rig, truth, options): no aliases (a few kilobytes of nested aliases expand to
gigabytes), no duplicate keys (the last one would win without a word), at most
``MAX_YAML_DEPTH`` levels of nesting (deeper input would overflow the recursive composer).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def format_float(x: float, *, digits: int, fixed_point: bool = False) -> str:
    """Text of a finite float: ``digits`` significant digits (``repr`` of the rounded value), or
    with ``fixed_point`` ``digits`` decimals without trailing zeros (``1.5``, ``2.0``; ``-0`` is
    ``0.0``)."""
    if not fixed_point:
        return repr(float(f"{float(x):.{digits}g}"))
    s = f"{float(x):.{digits}f}".rstrip("0")
    if s.endswith("."):
        s += "0"
    return "0.0" if s in ("-0.0", "-0") else s


def to_plain(value: Any, *, float_digits: int | None = None, fixed_point: bool = False) -> Any:
    """Numpy values, mappings and tuples as plain Python data (dict, list, bool, int, float).

    Args:
        value: The data.
        float_digits: Round finite floats as ``format_float`` writes them (default: keep).
        fixed_point: ``float_digits`` counts decimals, not significant digits.
    """
    if isinstance(value, np.ndarray):
        return to_plain(value.tolist(), float_digits=float_digits, fixed_point=fixed_point)
    if isinstance(value, Mapping):
        return {str(k): to_plain(v, float_digits=float_digits, fixed_point=fixed_point)
                for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v, float_digits=float_digits, fixed_point=fixed_point) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if float_digits is None or not math.isfinite(x):
            return x
        return float(format_float(x, digits=float_digits, fixed_point=fixed_point))
    return value


def dump_yaml(
    data: Any,
    *,
    float_digits: int,
    fixed_point: bool = False,
    flow_lists_only: bool = False,
    width: int = 100,
) -> str:
    """``data`` (through ``to_plain``) as YAML text with sorted keys.

    Args:
        data: The data.
        float_digits: Significant digits of floats (decimals with ``fixed_point``).
        fixed_point: See ``format_float``.
        flow_lists_only: Lists of scalars on one line, everything else in block style
            (default: PyYAML's choice, every collection of plain scalars on one line).
        width: Preferred line width.
    """
    import yaml

    class _Dumper(yaml.SafeDumper):
        pass

    def _float(dumper: yaml.SafeDumper, value: float) -> yaml.Node:
        if not math.isfinite(value):
            return dumper.represent_float(value)
        return dumper.represent_scalar("tag:yaml.org,2002:float",
                                       format_float(value, digits=float_digits,
                                                    fixed_point=fixed_point))

    def _list(dumper: yaml.SafeDumper, value: list[Any]) -> yaml.Node:
        flow = all(not isinstance(v, dict | list) for v in value)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)

    _Dumper.add_representer(float, _float)
    if flow_lists_only:
        _Dumper.add_representer(list, _list)
    return yaml.dump(to_plain(data, float_digits=float_digits, fixed_point=fixed_point),
                     Dumper=_Dumper, sort_keys=True, default_flow_style=False if flow_lists_only
                     else None, width=width, allow_unicode=True)


def json_floats(values: Any, digits: int = 9) -> list[float | None]:
    """JSON-safe floats (NaN and infinities -> null) with ``digits`` significant digits."""
    return [None if not math.isfinite(float(v)) else float(f"{float(v):.{digits}g}")
            for v in values]


MAX_YAML_DEPTH = 64
"""Nesting levels a loaded YAML document may have (the calibration file needs 6)."""


def load_yaml(text: str) -> Any:
    """``yaml.safe_load`` that refuses aliases, duplicate keys and nesting deeper than
    ``MAX_YAML_DEPTH`` with a ``yaml.MarkedYAMLError`` naming the line (see
    ``yaml_error_text``)."""
    import yaml

    return yaml.load(text, Loader=_strict_loader())  # a SafeLoader subclass: no tag runs


class StrictYAMLError(Exception):
    """Marker mixin of the strict loader's refusals (their ``problem`` is the message)."""


_LOADER: Any = None


def _strict_loader() -> Any:
    global _LOADER
    if _LOADER is not None:
        return _LOADER
    import yaml

    class RefusedError(StrictYAMLError, yaml.MarkedYAMLError):
        pass

    class StrictLoader(yaml.SafeLoader):
        _depth = 0

        def compose_node(self, parent: Any, index: Any) -> Any:
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                raise RefusedError(problem=f"has an alias (*{event.anchor}); YAML aliases are not "
                                      "allowed, write the values out",
                              problem_mark=event.start_mark)
            self._depth += 1
            try:
                if self._depth > MAX_YAML_DEPTH:
                    raise RefusedError(problem=f"nests deeper than {MAX_YAML_DEPTH} levels",
                                  problem_mark=self.peek_event().start_mark)
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            seen: set[Any] = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    dup = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: the base class says so
                    break
                if dup:
                    raise RefusedError(problem=f"has the key {key!r} twice (a duplicate key); keep "
                                          "one of them",
                                  problem_mark=key_node.start_mark)
            return super().construct_mapping(node, deep=deep)

    _LOADER = StrictLoader
    return StrictLoader


def yaml_error_text(exc: Exception, *, way_out: str | None = None) -> str:
    """Why PyYAML's safe loader refused a text: the end of a one-line message that starts with
    the file's name (``f"rig file {path}{yaml_error_text(exc)}"``).

    A tag the safe loader does not construct (``!!python/object/apply:...``: never run) is
    named as such; anything else is invalid YAML (then ``way_out``, if given). Both with the
    line, when PyYAML knows it.
    """
    import yaml

    mark = getattr(exc, "problem_mark", None)
    line = f" (line {mark.line + 1})" if mark is not None else ""
    problem = str(getattr(exc, "problem", "") or "")
    if isinstance(exc, StrictYAMLError):
        return f" {problem}{line}"
    if isinstance(exc, yaml.constructor.ConstructorError) and "for the tag " in problem:
        tag = problem.rsplit("for the tag ", 1)[1].strip().strip("'")
        tag = tag.replace("tag:yaml.org,2002:", "!!", 1)
        return (f": YAML tag {tag} is not allowed{line}; the file holds plain data (mappings, "
                "lists, numbers, strings) and nothing in it is constructed or run")
    return f" is not valid YAML{line}" + (f"; {way_out}" if way_out else "")
