"""The container ``synth`` writes: from the output's suffix, or given and then matching it."""

from __future__ import annotations

from pathlib import Path

from biotac_calib.core.errors import UsageError, param

SUFFIX_FORMATS = {".bag": "bag", ".mcap": "mcap"}
"""The recording suffixes ``synth`` writes, and their container."""


def synth_format(scenario: str, output: Path, fmt: str | None) -> str:
    """The container of a synthetic recording written to ``output`` (``fmt`` None: from its
    suffix).

    Raises:
        UsageError: An unknown scenario or container, a suffix the readers do not know (the
            file could not be read back), a container other than its suffix's, a folder.
    """
    from biotac_calib.sim.scenarios import SCENARIOS, SYNTH_FORMATS

    if scenario not in SCENARIOS:
        raise UsageError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    suffix = output.suffix.lower()
    by_suffix = SUFFIX_FORMATS.get(suffix)
    if by_suffix is None:
        raise UsageError(f"{param('output')} {output}: name the recording .bag (ROS1) or .mcap "
                         "(ROS 2)")
    fmt = by_suffix if fmt is None else fmt
    if fmt not in SYNTH_FORMATS:
        raise UsageError(f"unknown {param('format')} {fmt!r}; choose bag or mcap")
    if by_suffix != fmt:
        raise UsageError(f"{param('output')} {output} has suffix {suffix} but {param('format')} "
                         f"is {fmt}; name the file .{fmt} or drop {param('format')}")
    if output.exists() and output.is_dir():
        raise UsageError(f"{param('output')} {output} is a folder; give a file name ending in "
                         f".{fmt}")
    return fmt
