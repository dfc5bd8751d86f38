"""Bounds of option values: finite, positive, integer ranges and grid sizes.

Light (no numpy) like ``options``, which re-exports these; each raises ``OptionError`` naming
the parameter, so a request that cannot fit (a grid of 10^10 exponents) is a usage error before
anything is allocated.
"""

from __future__ import annotations

import math

from biotac_calib.core.errors import OptionError

MAX_EXPONENTS = 5000
"""Most exponents a sweep scores (each costs a pass over the samples)."""
MAX_FOLDS = 100
"""Most press folds of a sweep (each scores the grid on the other folds)."""


def check_positive(**values: float) -> None:
    """``OptionError`` for a value that is NaN, infinite or <= 0 (named by its parameter)."""
    for name, x in values.items():
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise OptionError(name, f"must be a finite number > 0, not {x!r}")
        if not math.isfinite(x) or x <= 0:
            raise OptionError(name, f"must be a finite number > 0, not {x:g}")


def check_int_at_least(name: str, value: int, low: int, high: int | None = None) -> None:
    """``OptionError`` unless ``value`` is an integer >= ``low`` (and <= ``high``)."""
    if (isinstance(value, bool) or not isinstance(value, int) or value < low
            or (high is not None and value > high)):
        bound = f">= {low}" if high is None else f"in {low}..{high}"
        raise OptionError(name, f"must be an integer {bound}, not {value}")


def exponent_count(n_min: float, n_max: float, n_step: float) -> int:
    """How many exponents ``exponent_grid`` gives (without building it; past
    ``MAX_EXPONENTS``, e.g. 1e300 / 1e-300, it says ``MAX_EXPONENTS + 1``)."""
    span = (n_max - n_min) / n_step
    return math.floor(span + 1e-9) + 1 if span + 1e-9 < MAX_EXPONENTS else MAX_EXPONENTS + 1


def check_grid_size(name: str, low: float, high: float, step: float, what: str) -> None:
    """``OptionError(name)`` for a grid ``low..high`` by ``step`` of more than ``MAX_EXPONENTS``
    values, before anything is allocated (an infinite count too)."""
    span = (high - low) / step
    if not span + 1e-9 < MAX_EXPONENTS:
        raise OptionError(name, f"{step:g} gives {span + 1:.3g} {what} from {low:g} to {high:g}; "
                                f"at most {MAX_EXPONENTS}, take a larger step or a narrower range")


def check_exponent_count(n_min: float, n_max: float, n_step: float) -> None:
    """``OptionError`` for a grid of more than ``MAX_EXPONENTS`` values."""
    check_grid_size("n_step", n_min, n_max, n_step, "exponents")
