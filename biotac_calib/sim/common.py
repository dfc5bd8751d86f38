"""Pieces the scenarios share: seeded streams, the hand, the truth's common part, press
shapes, contact points, and the validation of scenario parameters."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from biotac_calib import __version__
from biotac_calib.core.errors import OptionError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM, project_to_surface
from biotac_calib.ingest.recording import FINGERS
from biotac_calib.sim.model import (
    DEFAULT_CONSTANTS,
    MODEL_VERSION,
    N_PAC,
    ContactTrack,
    ModelConstants,
    SensorCounts,
    SensorParams,
    simulate_sensor,
)
from biotac_calib.sim.synth_recording import BIOTAC_ALL, START_T_NS, TACTILE_TOPIC, FloatArray, IntArray

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

SCENARIO_CODE = {"coldstart": 1, "probe": 2, "grasp": 3}
"""Part of every random seed: the same seed gives each scenario its own streams."""

ROOM_C = 24.0
"""Temperature of the probe and of the air."""
PROBE_COUPLING_PER_S = 1.0 / 6000.0
"""Thermal coupling of the 4 mm plastic probe tip (pulls ~0.01 C per second of contact)."""
GRASP_COUPLING_PER_S = 1.0 / 600.0
"""Thermal coupling of a grasped object (a 15 C cup lowers the thermistor ~5 C in 2 min)."""


def scenario_rng(seed: int, scenario: str, stream: int) -> np.random.Generator:
    """The random stream ``stream`` of a scenario's session (independent of the others)."""
    return np.random.default_rng([seed, SCENARIO_CODE[scenario], stream])


def simulate_hand(hand: dict[str, SensorParams], t_s: FloatArray,
                  contacts: dict[str, ContactTrack], seed: int, scenario: str, *,
                  constants: ModelConstants = DEFAULT_CONSTANTS) -> dict[str, SensorCounts]:
    """Counts of every finger of ``hand`` at times ``t_s``; ``contacts`` by touched finger."""
    return {
        s: simulate_sensor(p, t_s, contacts.get(s),
                           seed=[seed, SCENARIO_CODE[scenario], 2, i], constants=constants)
        for i, (s, p) in enumerate(hand.items())
    }


def noise_scaled(scale: float, constants: ModelConstants = DEFAULT_CONSTANTS) -> ModelConstants:
    """``constants`` with every white-noise constant (``noise_*``: electrodes, pdc, tdc, tac,
    pac) times ``scale``: a quieter (< 1) or noisier (> 1) sensor than the built-in one. The
    same seed draws the same standard normals, so only their size changes."""
    if scale == 1.0:
        return constants
    return replace(constants, **{f.name: getattr(constants, f.name) * scale
                                 for f in fields(constants) if f.name.startswith("noise_")})


def base_truth(scenario: str, seed: int, hand: dict[str, SensorParams], n: int,
               rate_hz: float, on_before_s: float, *,
               constants: ModelConstants = DEFAULT_CONSTANTS) -> dict[str, Any]:
    """The part of the truth every scenario writes (its ``presses`` still empty)."""
    sensors = {}
    for s, p in hand.items():
        d = p.truth(constants)
        d["on_before_s"] = on_before_s
        sensors[s] = d
    return {
        "generator": f"biotac-calib {__version__}",
        "model_version": MODEL_VERSION,
        "scenario": scenario,
        "seed": seed,
        "recording_start_t_ns": START_T_NS,
        "duration_s": n / rate_hz,
        "tactile": {"topic": TACTILE_TOPIC, "msgtype": BIOTAC_ALL, "rate_hz": rate_hz,
                    "messages": n, "sensors": list(FINGERS), "pac_per_message": N_PAC,
                    "pac0_pac1": "the last two of pac[] (most recent 2 kHz samples)"},
        "unplugged": [s for s, p in hand.items() if p.unplugged],
        "model": constants.to_dict(),
        "sensors": sensors,
        "presses": [],
    }


def press_force(t: FloatArray, start: FloatArray, rise: FloatArray, hold: FloatArray,
                fall: FloatArray, peak: FloatArray) -> tuple[FloatArray, IntArray]:
    """Raised-cosine presses: force at ``t`` and the index of the press (-1 outside presses).

    Press k rises over ``rise[k]`` from ``start[k]``, holds ``peak[k]`` for ``hold[k]``, falls
    over ``fall[k]``; presses must not overlap.
    """
    k = np.searchsorted(start, t, side="right") - 1
    kk = np.clip(k, 0, None)
    u = t - start[kk]
    r, h, f, p = rise[kk], hold[kk], fall[kk], peak[kk]
    inside = (k >= 0) & (u < r + h + f)
    force = np.where(
        u < r, p * (1 - np.cos(np.pi * np.clip(u / r, 0, 1))) / 2,
        np.where(u < r + h, p, p * (1 + np.cos(np.pi * np.clip((u - r - h) / f, 0, 1))) / 2),
    )
    force = np.where(inside, force, 0.0)
    return force, np.where(inside, k, -1)


def surface_points_near(electrodes: IntArray, rng: np.random.Generator, spread_mm: float
                        ) -> FloatArray:
    """Random skin points around the given (0-based) electrodes' surface positions."""
    p = ELECTRODE_SURFACE_MM[electrodes] + spread_mm * rng.standard_normal((electrodes.size, 3))
    return project_to_surface(p)


def electrode_cycle(n: int, rng: np.random.Generator) -> IntArray:
    """``n`` electrode indices (0-based) going through shuffled rounds of all 19."""
    rounds = -(-n // 19)
    return np.concatenate([rng.permutation(19) for _ in range(rounds)])[:n].astype(np.int64)


def pose(translation: Sequence[float], quat: Sequence[float]) -> tuple[Rotation, FloatArray]:
    """A rig transform as (rotation, translation)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(np.asarray(quat, float)), np.asarray(translation, float)


# ---------------------------------------------------------------------------------------------
# Parameter validation

MAX_ON_BEFORE_S = 7 * 86400.0
"""Longest warm-up before a recording that the parameters accept (a week)."""


def check_number(name: str, value: object, low: float, high: float, *, low_open: bool = False,
                 high_open: bool = False, unit: str = "") -> None:
    """Raise ``OptionError(name)`` unless ``value`` is a finite real number in the interval."""
    interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}{unit}"
    x = float(value) if isinstance(value, numbers.Real) and not isinstance(value, bool) else None
    if (x is None or not math.isfinite(x) or (x <= low if low_open else x < low)
            or (x >= high if high_open else x > high)):
        raise OptionError(name, f"must be in {interval}, not {value!r}")


def check_count(name: str, value: object, low: int, high: int) -> None:
    """Raise ``OptionError(name)`` unless ``value`` is an integer in ``low..high``."""
    n = int(value) if isinstance(value, numbers.Integral) and not isinstance(value, bool) else None
    if n is None or not low <= n <= high:
        raise OptionError(name, f"must be an integer in {low}..{high}, not {value!r}")


@dataclass(frozen=True, kw_only=True)
class ScenarioParams:
    """What every scenario takes; each scenario's parameters extend it.

    Attributes:
        seed: Hand and session seed (a non-negative integer).
        unplugged: Fingers that read as unplugged (stored as a tuple).
    """

    seed: int = 0
    unplugged: Sequence[str] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise OptionError("seed", f"must be a non-negative integer, not {self.seed!r}")
        if isinstance(self.unplugged, str):  # "rf" is not the fingers r and f
            raise OptionError("unplugged", f"must be a list of fingers, not {self.unplugged!r}")
        # frozen: the tuple is written once, here, so the parameters stay hashable
        object.__setattr__(self, "unplugged", tuple(self.unplugged))
        bad = [u for u in self.unplugged if u not in FINGERS]
        if bad:
            raise OptionError("unplugged", f"has unknown finger(s) {', '.join(map(str, bad))}; "
                                           f"use {' '.join(FINGERS)}")


P = TypeVar("P", bound=ScenarioParams)


def resolve_params(cls: type[P], params: P | None, fields: dict[str, Any]) -> P:
    """``params`` with ``fields`` replaced, or ``cls(**fields)`` when there is no ``params``."""
    if params is None:
        return cls(**fields)
    return replace(params, **fields) if fields else params
