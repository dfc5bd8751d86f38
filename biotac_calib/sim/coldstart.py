"""The cold start scenario: all five fingers idle from power-on while they warm up."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.sim.common import (
    ScenarioParams,
    base_truth,
    check_number,
    resolve_params,
    scenario_rng,
    simulate_hand,
)
from biotac_calib.sim.model import sample_hand
from biotac_calib.sim.synth_recording import (
    DEFAULT_RIG,
    Synthesis,
    SynthResult,
    check_format,
    grid_ns,
    log_times,
    write_synthesis,
)


@dataclass(frozen=True, kw_only=True)
class ColdstartParams(ScenarioParams):
    """Parameters of a cold start (and, inherited, ``seed`` and ``unplugged``).

    Attributes:
        minutes: Length, in (0, 600] (the thesis used 45 minutes).
        rate_hz: Tactile rate, in [1, 1000].
    """

    minutes: float = 45.0
    rate_hz: float = 100.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_number("minutes", self.minutes, 0, 600, low_open=True)
        check_number("rate_hz", self.rate_hz, 1, 1000, unit=" Hz")


def build_coldstart(params: ColdstartParams | None = None, **fields: Any) -> Synthesis:
    """All five fingers idle from power-on while they warm up (see ``coldstart``).

    Args:
        params: The parameters; default ``ColdstartParams()``.
        **fields: ``ColdstartParams`` fields that replace those of ``params``.
    """
    p = resolve_params(ColdstartParams, params, fields)
    n = max(2, round(p.minutes * 60 * p.rate_hz))
    t_rel = np.arange(n) / p.rate_hz
    hand = sample_hand(p.seed, unplugged=tuple(p.unplugged))
    counts = simulate_hand(hand, t_rel, {}, p.seed, "coldstart")
    stamps = grid_ns(n, p.rate_hz)
    log = log_times(stamps, scenario_rng(p.seed, "coldstart", 4), 0.0015, 0.0003)
    truth = base_truth("coldstart", p.seed, hand, n, p.rate_hz, 0.0)
    return Synthesis("coldstart", stamps, log, counts, truth, DEFAULT_RIG)


def coldstart(path: Path | str, *, fmt: str = "bag", params: ColdstartParams | None = None,
              **fields: Any) -> SynthResult:
    """Write a cold start at ``path``, then its rig and truth files beside it.

    Args:
        path: Recording to write (``.bag`` / ``.mcap``).
        fmt: Container, see ``biotac_calib.ingest.recording_writer.FORMATS``.
        params: The parameters; default ``ColdstartParams()``.
        **fields: ``ColdstartParams`` fields (``seed``, ``minutes``, ...) replacing those of
            ``params``.
    """
    check_format(fmt)
    return write_synthesis(build_coldstart(params, **fields), path, fmt=fmt)
