"""Parameters of the preprocessing pipeline (thesis fig. 3.6, section 3.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from biotac_calib.core.errors import UsageError, param


@dataclass(frozen=True)
class PipelineConfig:
    """Settings of the filter (3.2.2) and normalization (3.2.3) stages.

    The defaults are the lab runtime's (EMA alpha 0.5, SKIP 25, HISTORY 5, PDC_TH 5, ELEC_TH 15)
    plus the automatic reset of a stuck offset (``auto_reset_pushes`` 6; 0 is the runtime's
    machine exactly).

    Attributes:
        ema_alpha: Weight of the new sample in eq. 3.7, in (0, 1]; 1 disables the filter.
        skip: A tared pdc value joins the history every ``skip`` samples.
        history: Number of pdc values the history holds (HISTORY).
        pdc_threshold: The history mean must be below this (counts; a negative mean counts).
        electrode_threshold: The tared electrode range (max - min over the electrodes of the
            current sample) must be below this (counts).
        manual_resets_ns: Times (ns, same clock as the stream) of manual offset resets, the
            runtime's reset service; each applies at the first sample at or after its time.
        auto_reset_pushes: Automatic reset of a stuck offset (the thesis' situation 5, which it
            leaves to a manual reset): after this many pushes in a row with a full history whose
            pdc part of the check passes while the electrode part fails, the offset is re-taken
            as by a manual reset. 0 disables it (the lab runtime's machine).
    """

    ema_alpha: float = 0.5
    skip: int = 25
    history: int = 5
    pdc_threshold: float = 5.0
    electrode_threshold: float = 15.0
    manual_resets_ns: tuple[int, ...] = ()
    auto_reset_pushes: int = 6

    def __post_init__(self) -> None:
        if not (0.0 < self.ema_alpha <= 1.0):
            raise UsageError(f"EMA alpha must be in (0, 1], not {self.ema_alpha}")
        if int(self.skip) != self.skip or self.skip < 1:
            raise UsageError(f"skip must be a positive integer, not {self.skip}")
        if int(self.history) != self.history or self.history < 1:
            raise UsageError(f"history must be a positive integer, not {self.history}")
        k = self.auto_reset_pushes
        if (isinstance(k, bool) or not isinstance(k, (int, float)) or not math.isfinite(k)
                or int(k) != k or k < 0):
            raise UsageError(f"{param('auto_reset_pushes')} must be an integer >= 0 (0 "
                             f"disables the automatic reset), not {k!r}")
        object.__setattr__(self, "auto_reset_pushes", int(k))
        for name in ("pdc_threshold", "electrode_threshold"):
            if not math.isfinite(getattr(self, name)):
                raise UsageError(f"{name} must be a finite number")
        object.__setattr__(self, "manual_resets_ns",
                           tuple(sorted(int(t) for t in self.manual_resets_ns)))


DEFAULT_CONFIG = PipelineConfig()
"""The lab runtime's settings with the automatic reset of a stuck offset (the default of every
pipeline function)."""
