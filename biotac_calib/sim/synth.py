"""``synthesize``: one scenario by name, the ``biotac-calib synth`` command's library job."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

from biotac_calib.core.errors import OptionError, UsageError, param
from biotac_calib.sim.coldstart import ColdstartParams, build_coldstart
from biotac_calib.sim.common import ScenarioParams
from biotac_calib.sim.grasp_scenario import GraspParams, build_grasp
from biotac_calib.sim.probe import ProbeParams, build_probe
from biotac_calib.sim.synth_recording import Synthesis, SynthResult, check_format, write_synthesis

SCENARIOS = ("coldstart", "probe", "grasp")


class Scenario(NamedTuple):
    """A scenario's parameters class, its builder, and what ``synthesize``'s size sets.

    Attributes:
        params: The frozen parameters dataclass (owns the defaults).
        build: Parameters -> ``Synthesis``.
        size_option: The ``synthesize`` argument that sizes it (``minutes`` or ``presses``).
        size_field: The ``params`` field that argument sets.
    """

    params: type[ScenarioParams]
    build: Callable[[Any], Synthesis]
    size_option: str
    size_field: str


SCENARIO_TABLE: dict[str, Scenario] = {
    "coldstart": Scenario(ColdstartParams, build_coldstart, "minutes", "minutes"),
    "probe": Scenario(ProbeParams, build_probe, "presses", "presses"),
    "grasp": Scenario(GraspParams, build_grasp, "presses", "grasps"),
}


GRASP_ONLY = ("wrench", "noise_scale")
"""``synthesize`` arguments only the grasp scenario takes (``GraspParams`` fields)."""


def scenario_params(scenario: str, *, seed: int = 0, minutes: float | None = None,
                    presses: int | None = None, unplugged: Sequence[str] = (),
                    wrench: bool = False, noise_scale: float | None = None
                    ) -> ScenarioParams:
    """The parameters ``synthesize`` builds for ``scenario`` (unset sizes keep the defaults).

    Raises:
        UsageError: Unknown scenario.
        OptionError: A size, ``wrench`` or ``noise_scale`` that does not apply to the
            scenario, or a value out of range.
    """
    entry = SCENARIO_TABLE.get(scenario)
    if entry is None:
        raise UsageError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    fields: dict[str, Any] = {"seed": seed, "unplugged": unplugged}
    for name, value in (("wrench", wrench or None), ("noise_scale", noise_scale)):
        if value is None:
            continue
        if scenario != "grasp":
            raise OptionError(name, f"does not apply to {scenario} (only to grasp)")
        fields[name] = value
    for option, value in (("minutes", minutes), ("presses", presses)):
        if value is None:
            continue
        if option != entry.size_option:
            raise OptionError(option, f"does not apply to {scenario}; "
                                      f"use {param(entry.size_option)}")
        fields[entry.size_field] = value
    try:
        return entry.params(**fields)
    except OptionError as exc:
        if exc.parameter == entry.size_option or exc.parameter != entry.size_field:
            raise
        # name the argument the caller gave (``presses``), not the field it set (``grasps``)
        problem = str(exc).removeprefix(f"{param(exc.parameter)} ")
        raise OptionError(entry.size_option, f"({exc.parameter}) {problem}") from None


def synthesize(
    scenario: str,
    path: Path | str,
    *,
    fmt: str = "bag",
    seed: int = 0,
    minutes: float | None = None,
    presses: int | None = None,
    unplugged: Sequence[str] = (),
    wrench: bool = False,
    noise_scale: float | None = None,
) -> SynthResult:
    """Write one scenario (``coldstart``, ``probe`` or ``grasp``); the ``synth`` command.

    ``minutes`` is the cold start's length; ``presses`` the probe's presses or the grasp's
    grasps; unset, they keep the parameters' defaults (``ColdstartParams`` etc.). ``wrench``
    (an instrumented object's F/T) and ``noise_scale`` (the sensor's noise against the
    built-in one) are the grasp's (``GraspParams``). Options that do not apply to the
    scenario are an ``OptionError``.
    """
    params = scenario_params(scenario, seed=seed, minutes=minutes, presses=presses,
                             unplugged=unplugged, wrench=wrench, noise_scale=noise_scale)
    check_format(fmt)
    return write_synthesis(SCENARIO_TABLE[scenario].build(params), path, fmt=fmt)
