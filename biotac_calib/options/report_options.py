"""Options of ``report_job`` and ``compare_job``: frozen dataclasses, no heavy imports.

``ReportOptions`` holds the settings the report's steps share and builds each step's own
options from them (so a report run's ``options.yaml`` has every step's resolved options).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from biotac_calib.core.errors import OptionError
from biotac_calib.options.step_options import (
    ELECTRODE_METHODS,
    ElectrodeOptions,
    EvaluateOptions,
    LearnedOptions,
    PdcOptions,
    ReplayGraspOptions,
    ReplayOptions,
    SimulateGraspOptions,
    SweepOptions,
    TemperatureOptions,
    _two_fingers,
    check_int_at_least,
    check_positive,
    options_dict,
)


@dataclass(frozen=True)
class CompareOptions:
    """Options of ``compare_job`` (``biotac-calib compare``).

    Attributes:
        sigma: A figure got worse when it moved in its worse direction by more than ``sigma``
            times the combined noise of the two runs, sqrt(noise_a^2 + noise_b^2).
    """

    sigma: float = 2.0

    def __post_init__(self) -> None:
        # 0 is allowed: worse is then any move past the float floor
        if (isinstance(self.sigma, bool) or not isinstance(self.sigma, (int, float))
                or not math.isfinite(self.sigma) or self.sigma < 0):
            raise OptionError("sigma", f"must be a finite number >= 0, not {self.sigma!r}")


@dataclass(frozen=True)
class ReportOptions:
    """Options of ``report_job`` (``biotac-calib report``): the steps' shared settings.

    Attributes:
        sensor: The probed sensor (None: found from the recordings, ``resolve_report_options``).
        fingers: The grasp's first finger and thumb (None: found from the grasp recording).
        min_tdc_range: Least idle tdc range of the temperature fit (counts).
        min_force_n: Least force of a scored contact sample (N).
        folds: Press folds of every held-out figure (sweep, learned, evaluate).
        seed: Seed of the press folds and of the first simulated grasp.
        grasp_seeds: Simulated grasps (seeds ``seed`` .. ``seed + grasp_seeds - 1``).
        grasp_target_n: Grip force of the simulated grasps (N) when the calibration has the
            force sections; without them the grasp holds ``grasp_target_pdc`` counts.
        grasp_target_pdc: Grip target in normalized pdc counts without a force calibration
            (the thesis' 150, fig. 4.4).
    """

    sensor: str | None = None
    fingers: tuple[str, str] | None = None
    min_tdc_range: float = 30.0
    min_force_n: float = 0.3
    folds: int = 5
    seed: int = 0
    grasp_seeds: int = 5
    grasp_target_n: float = 1.0
    grasp_target_pdc: float = 150.0

    def __post_init__(self) -> None:
        check_positive(min_tdc_range=self.min_tdc_range, min_force_n=self.min_force_n,
                       grasp_target_n=self.grasp_target_n,
                       grasp_target_pdc=self.grasp_target_pdc)
        check_int_at_least("grasp_seeds", self.grasp_seeds, 1, 100)
        check_int_at_least("seed", self.seed, 0)
        if self.fingers is not None:
            object.__setattr__(self, "fingers", _two_fingers(self.fingers))
        # every step's own bounds, before any work (a sensor still to be found stands in as ff)
        steps = self if self.sensor is not None else dataclasses.replace(self, sensor="ff")
        steps.temperature()
        steps.sweep()
        steps.learned()
        steps.evaluate()
        steps.simulate_grasp(0, force_mode=True)

    @property
    def probed(self) -> str:
        """The probed sensor (``ff`` until the recordings are resolved)."""
        return self.sensor or "ff"

    @property
    def simulated_fingers(self) -> tuple[str, str]:
        """The calibration's sensors the simulated first finger and thumb use: the grasp's
        fingers, else the probed sensor and the Shadow hand's thumb."""
        if self.fingers is not None:
            return self.fingers
        return ("ff", "th") if self.probed in ("ff", "th") else (self.probed, "th")

    def temperature(self) -> TemperatureOptions:
        """The temperature fit's options (every sensor of the cold start)."""
        return TemperatureOptions(min_tdc_range=self.min_tdc_range)

    def replay(self) -> ReplayOptions:
        """The replay's options (every sensor; the stages the figures draw)."""
        return ReplayOptions()

    def sweep(self) -> SweepOptions:
        """The exponent sweep's options."""
        return SweepOptions(sensor=self.probed, min_force_n=self.min_force_n, folds=self.folds,
                            seed=self.seed)

    def electrodes(self, method: str) -> ElectrodeOptions:
        """One electrode method's options."""
        return ElectrodeOptions(method=method, sensor=self.probed)

    def pdc(self) -> PdcOptions:
        """The pdc transfer functions' options."""
        return PdcOptions(sensor=self.probed)

    def learned(self) -> LearnedOptions:
        """The learned estimators' options."""
        return LearnedOptions(sensor=self.probed, folds=self.folds, seed=self.seed)

    def evaluate(self) -> EvaluateOptions:
        """The evaluation's options (the electrode methods compared, fig. 3.23)."""
        return EvaluateOptions(sensor=self.probed, folds=self.folds, seed=self.seed,
                               contact_min_force_n=max(self.min_force_n, 0.1),
                               compare_electrode_methods=True)

    def simulate_grasp(self, k: int, *, force_mode: bool) -> SimulateGraspOptions:
        """The ``k``-th simulated grasp: in newtons with a force calibration, else in pdc."""
        if force_mode:
            return SimulateGraspOptions(target_force_n=self.grasp_target_n, seed=self.seed + k,
                                        fingers=self.simulated_fingers)
        return SimulateGraspOptions(target_force_n=None, target_pdc=self.grasp_target_pdc,
                                    seed=self.seed + k, fingers=self.simulated_fingers)

    def replay_grasp(self) -> ReplayGraspOptions:
        """The grasp replay's options."""
        return ReplayGraspOptions(target_force_n=self.grasp_target_n,
                                  fingers=self.fingers or ReplayGraspOptions.fingers)

    def resolved(self) -> dict[str, Any]:
        """Every option of the run, the steps' included."""
        return {**options_dict(self), "steps": {
            "temperature": options_dict(self.temperature()),
            "replay": options_dict(self.replay()),
            "sweep": options_dict(self.sweep()),
            "electrodes": {m: options_dict(self.electrodes(m)) for m in ELECTRODE_METHODS},
            "pdc": options_dict(self.pdc()), "learned": options_dict(self.learned()),
            "evaluate": options_dict(self.evaluate()),
            "simulate_grasp": options_dict(self.simulate_grasp(0, force_mode=True)),
            "replay_grasp": options_dict(self.replay_grasp())}}
