"""The options of every job: frozen dataclasses that own their defaults and check themselves.

This module imports nothing heavy (no numpy), so the command line takes its flags' defaults
from here (``n_min: float = SweepOptions.n_min``) and ``--help`` stays instant. Each class
validates itself in ``__post_init__`` and raises ``OptionError`` naming the field (finite,
positive, bounded); a job's resolved options are saved with its results (``options.yaml``)
and in the calibration's provenance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from biotac_calib.core.checks import MAX_EXPONENTS as MAX_EXPONENTS
from biotac_calib.core.checks import (
    MAX_FOLDS,
    check_exponent_count,
    check_grid_size,
    check_int_at_least,
    exponent_count,
)
from biotac_calib.core.checks import check_positive as check_positive
from biotac_calib.core.errors import OptionError, UsageError, param
from biotac_calib.core.plain_options import options_dict as options_dict
from biotac_calib.core.plain_options import options_from_dict as options_from_dict

if TYPE_CHECKING:

    from biotac_calib.options.pipeline_config import PipelineConfig


STAGES = ("raw", "temperature", "filtered", "normalized", "calibrated")
"""Stages ``replay`` can export, in pipeline order."""








@dataclass(frozen=True)
class TemperatureOptions:
    """Options of ``fit_temperature_job`` (``biotac-calib fit-temperature``).

    Attributes:
        sensors: Only these sensor ids (None: every sensor of the recording).
        min_tdc_range: Smallest idle tdc range (counts) a fit accepts.
        guard_samples: Samples dropped around contacts (None: HISTORY * SKIP).
    """

    sensors: tuple[str, ...] | None = None
    min_tdc_range: float = 30.0
    guard_samples: int | None = None

    def __post_init__(self) -> None:
        check_positive(min_tdc_range=self.min_tdc_range)
        if self.min_tdc_range > 4095:  # no 12-bit range is larger
            raise OptionError("min_tdc_range", f"must be at most 4095, not {self.min_tdc_range:g}")
        if self.guard_samples is not None:
            check_int_at_least("guard_samples", self.guard_samples, 0)
        if self.sensors is not None:
            object.__setattr__(self, "sensors", tuple(str(s) for s in self.sensors))
            if not self.sensors:
                raise OptionError("sensors", "must name at least one sensor id, or be None")


@dataclass(frozen=True)
class SweepOptions:
    """Options of ``sweep_job`` (``biotac-calib sweep-exponent``).

    Attributes:
        sensor: The probed BioTac.
        n_min, n_max, n_step: The exponent grid (inclusive; at most ``MAX_EXPONENTS`` values).
        min_force_n: Least force of a scored sample and press threshold (N).
        max_offset_mm: Samples whose probe tip is farther off the skin are dropped (mm).
        folds: Press folds of the held-out score.
        seed: Seed of the press folds.
    """

    sensor: str = "ff"
    n_min: float = 0.1
    n_max: float = 5.0
    n_step: float = 0.1
    min_force_n: float = 0.3
    max_offset_mm: float = 5.0
    folds: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        check_positive(n_min=self.n_min, n_max=self.n_max, n_step=self.n_step,
                       min_force_n=self.min_force_n, max_offset_mm=self.max_offset_mm)
        check_int_at_least("folds", self.folds, 2, MAX_FOLDS)
        check_int_at_least("seed", self.seed, 0)
        if self.n_max < self.n_min:
            raise OptionError("n_max", f"{self.n_max:g} is below n_min {self.n_min:g}")
        if self.n_max > 1000:  # past it |e|^n weighs the largest electrode alone
            raise OptionError("n_max", f"must be at most 1000, not {self.n_max:g}")
        check_exponent_count(self.n_min, self.n_max, self.n_step)



@dataclass(frozen=True)
class ReplayOptions:
    """Options of ``replay_job`` (``biotac-calib replay``); the pipeline settings of 3.2.

    Attributes:
        sensors: Only these sensor ids (None: every plugged-in sensor).
        stages: Stages of the exported table (default the normalized one: the others on
            request, so a long replay stays smaller than its recording).
        ema_alpha, skip, history, pdc_threshold, electrode_threshold, auto_reset_pushes:
            ``PipelineConfig`` (``auto_reset_pushes`` 0: no automatic reset of a stuck offset,
            the thesis' machine exactly).
        reset_at_s: Manual offset resets, seconds from the recording start.
    """

    sensors: tuple[str, ...] | None = None
    stages: tuple[str, ...] = ("normalized",)
    ema_alpha: float = 0.5
    skip: int = 25
    history: int = 5
    pdc_threshold: float = 5.0
    electrode_threshold: float = 15.0
    reset_at_s: tuple[float, ...] = ()
    auto_reset_pushes: int = 6

    def __post_init__(self) -> None:
        check_positive(ema_alpha=self.ema_alpha, pdc_threshold=self.pdc_threshold,
                       electrode_threshold=self.electrode_threshold)
        stages = tuple(dict.fromkeys(self.stages))
        bad = [s for s in stages if s not in STAGES]
        if bad or not stages:
            raise UsageError(f"unknown {param('stages')} {', '.join(bad) or '(none)'}; choose "
                             f"from {', '.join(STAGES)}")
        object.__setattr__(self, "stages", stages)
        # 1e9 s (32 years) keeps t0 + s in int64 nanoseconds
        bad_times = [s for s in self.reset_at_s if not (math.isfinite(s) and abs(s) <= 1e9)]
        if bad_times:
            raise OptionError("reset_at_s", f"{bad_times[0]:g}: give a time in seconds from "
                                            "the recording start")
        # the normalization's cost grows with history * samples (1e9 never ends; 1000 is ~10 s
        # a sensor-hour at skip 1)
        check_int_at_least("skip", self.skip, 1, 100_000)
        check_int_at_least("history", self.history, 1, 1000)
        object.__setattr__(self, "reset_at_s", tuple(float(s) for s in self.reset_at_s))
        if self.sensors is not None:
            object.__setattr__(self, "sensors", tuple(str(s) for s in self.sensors))
        check_int_at_least("auto_reset_pushes", self.auto_reset_pushes, 0)
        self.config(0)  # the pipeline's own checks (EMA alpha in (0, 1], integer skip/history)

    def config(self, t0_ns: int) -> PipelineConfig:
        """The pipeline settings, manual resets on the clock of a recording starting at
        ``t0_ns``."""
        from biotac_calib.options.pipeline_config import PipelineConfig

        return PipelineConfig(
            ema_alpha=self.ema_alpha, skip=self.skip, history=self.history,
            pdc_threshold=self.pdc_threshold, electrode_threshold=self.electrode_threshold,
            manual_resets_ns=tuple(t0_ns + round(s * 1e9) for s in self.reset_at_s),
            auto_reset_pushes=self.auto_reset_pushes)


@dataclass(frozen=True)
class CameraTagOptions:
    """Where a recording's camera images are and how to detect its tags in them.

    Attributes:
        camera_info_topic: The ``sensor_msgs/CameraInfo`` topic.
        image_topic: The image topic (None: beside the camera info).
        tag_size_m: Tag side (black square) in metres.
        family: AprilTag family, ``16h5`` or ``36h11``.
    """

    camera_info_topic: str
    image_topic: str | None = None
    tag_size_m: float | None = None
    family: str = "16h5"

    def __post_init__(self) -> None:
        if self.tag_size_m is None:
            raise OptionError("tag_size_m", "is needed to detect tags in camera images, e.g. "
                                            "0.015 (metres)")
        if not math.isfinite(self.tag_size_m) or self.tag_size_m <= 0:
            raise OptionError("tag_size_m", f"must be a finite number > 0, not {self.tag_size_m:g}")


@dataclass(frozen=True)
class SensorModelOptions:
    """Options of ``fit_sensor_model_job`` (``biotac-calib fit-sensor-model``): a model of the
    probed sensor's response for the simulated grasp (``fit.sensor_model_fit``).

    Attributes:
        sensor: The probed BioTac.
        min_force_n: Press threshold of the ground truth (N).
        max_offset_mm: Tip-to-skin limit of the ground truth (mm).
        kernel_mm: Width of the model's point kernels on the skin (mm).
        folds: Press folds of the held-out fidelity.
        seed: Seed of the press folds.
    """

    sensor: str = "ff"
    min_force_n: float = 0.3
    max_offset_mm: float = 5.0
    kernel_mm: float = 2.5
    folds: int = 5
    seed: int = 0

    def __post_init__(self) -> None:
        check_positive(min_force_n=self.min_force_n, max_offset_mm=self.max_offset_mm,
                       kernel_mm=self.kernel_mm)
        if self.kernel_mm > 20.0:
            raise OptionError("kernel_mm", f"must be at most 20 mm (the skin's size), not "
                                           f"{self.kernel_mm:g}")
        check_int_at_least("folds", self.folds, 2, 20)
        check_int_at_least("seed", self.seed, 0)


@dataclass(frozen=True)
class PdcOptions:
    """Options of ``fit_pdc_job`` (``biotac-calib fit-pdc``), the pdc transfer functions of 3.5.2.

    Attributes:
        sensor: The probed BioTac.
        min_force_n: Least force of a fitted sample and press threshold (N). 0.1 N (the lab
            runtime's contact threshold) rather than the sweep's 0.3 N: the transfer runs from
            0 N, so the low forces anchor its intercept, and the F/T noise (mN) is far below it.
        max_offset_mm: Samples whose probe tip is farther off the skin are dropped (mm).
        min_samples: Least linear-range samples of an electrode location for its own transfer;
            fewer and it takes its region's (thesis fig. 3.25).
        knee_min_n, knee_max_n, knee_step_n: The grid the knee (end of the linear range) is
            chosen on (N, inclusive).
        linear_fraction: The transfers are fitted on forces up to this share of the knee,
            below the bend of the saturation.
    """

    sensor: str = "ff"
    min_force_n: float = 0.1
    max_offset_mm: float = 5.0
    min_samples: int = 50
    knee_min_n: float = 1.0
    knee_max_n: float = 4.0
    knee_step_n: float = 0.05
    linear_fraction: float = 0.9

    def __post_init__(self) -> None:
        check_positive(min_force_n=self.min_force_n, max_offset_mm=self.max_offset_mm,
                       knee_min_n=self.knee_min_n, knee_max_n=self.knee_max_n,
                       knee_step_n=self.knee_step_n, linear_fraction=self.linear_fraction)
        check_int_at_least("min_samples", self.min_samples, 3)
        if self.knee_max_n <= self.knee_min_n:
            raise OptionError("knee_max_n", f"{self.knee_max_n:g} must be above knee_min_n "
                                            f"{self.knee_min_n:g}")
        if self.knee_min_n <= self.min_force_n:
            raise OptionError("knee_min_n", f"{self.knee_min_n:g} must be above min_force_n "
                                            f"{self.min_force_n:g} (the knee ends the linear range)")
        check_grid_size("knee_step_n", self.knee_min_n, self.knee_max_n, self.knee_step_n,
                        "knees (N)")
        if self.linear_fraction > 1.0:
            raise OptionError("linear_fraction", f"must be in (0, 1], not {self.linear_fraction:g}")

    def knee_grid(self) -> list[float]:
        """The knees tried (N), ``knee_min_n`` to ``knee_max_n`` by ``knee_step_n``."""
        count = exponent_count(self.knee_min_n, self.knee_max_n, self.knee_step_n)
        return [round(self.knee_min_n + i * self.knee_step_n, 9) for i in range(count)]


@dataclass(frozen=True)
class EvaluateOptions:
    """Options of ``evaluate_job`` (``biotac-calib evaluate``).

    Attributes:
        sensor: The probed BioTac (None: the one in contact during the presses).
        folds: Press folds of every held-out figure (3..20, as the learned estimators need).
        seed: Seed of the press folds.
        min_force_n: Least force of a scored force sample (N); the force figures start low.
        contact_min_force_n: Least force of a scored contact sample (N), as in the sweep.
        max_offset_mm: Samples whose probe tip is farther off the skin are dropped (mm).
        compare_electrode_methods: Also score uncalibrated vs the three electrode methods.
        traces: Presses drawn in the force-over-time figure.
    """

    sensor: str | None = None
    folds: int = 5
    seed: int = 0
    min_force_n: float = 0.1
    contact_min_force_n: float = 0.3
    max_offset_mm: float = 5.0
    compare_electrode_methods: bool = False
    traces: int = 4

    def __post_init__(self) -> None:
        check_positive(min_force_n=self.min_force_n, contact_min_force_n=self.contact_min_force_n,
                       max_offset_mm=self.max_offset_mm)
        # The learned estimators choose their degree and penalty on the other folds' own folds:
        # the bounds of LearnedOptions, so a bad value fails here and not after the analytic work.
        check_int_at_least("folds", self.folds, 3)
        check_int_at_least("traces", self.traces, 1, 100)
        check_int_at_least("seed", self.seed, 0)
        if self.folds > 20:
            raise OptionError("folds", f"must be at most 20, not {self.folds}")
        if self.contact_min_force_n < self.min_force_n:
            raise OptionError("contact_min_force_n", f"{self.contact_min_force_n:g} is below "
                                                     f"min_force_n {self.min_force_n:g}")


ELECTRODE_METHODS = ("absolute", "partial", "minimum")
"""Electrode calibration methods of 3.4.4 (``biotac_calib.pipeline.electrode_stage.METHODS``)."""


@dataclass(frozen=True)
class ElectrodeOptions:
    """Options of ``fit_electrodes_job`` (``biotac-calib fit-electrodes``, thesis 3.4.4).

    Attributes:
        method: ``absolute`` (force), ``partial`` (eq. 3.12) or ``minimum`` (eq. 3.13).
        sensor: The probed BioTac.
        degree: Degree of the transfer polynomials.
        min_samples: Fewest samples an electrode needs to be calibrated (others are flagged).
        min_force_n: Least force of a fitted sample and press threshold (N; the lab's 0.1 N,
            so the transfer functions reach down toward zero force).
        max_offset_mm: Samples whose probe tip is farther off the skin are dropped (mm).
    """

    method: str = "absolute"
    sensor: str = "ff"
    degree: int = 3
    min_samples: int = 50
    min_force_n: float = 0.1
    max_offset_mm: float = 5.0

    def __post_init__(self) -> None:
        if self.method not in ELECTRODE_METHODS:
            raise OptionError("method", f"must be one of {', '.join(ELECTRODE_METHODS)}, not "
                                        f"{self.method!r}")
        if not isinstance(self.sensor, str) or not self.sensor:
            raise OptionError("sensor", "must be a sensor id such as ff")
        check_int_at_least("degree", self.degree, 1)
        if self.degree > 9:
            raise OptionError("degree", f"must be at most 9, not {self.degree}")
        check_int_at_least("min_samples", self.min_samples, max(10, self.degree + 1))
        check_positive(min_force_n=self.min_force_n, max_offset_mm=self.max_offset_mm)


MAX_RIDGE_ALPHAS = 50
"""Most ridge penalties ``fit_learned_job`` tries (each costs a solve per fold and degree)."""


@dataclass(frozen=True)
class LearnedOptions:
    """Options of ``fit_learned_job`` (``biotac-calib fit-learned``) and of the learned
    estimators that ``evaluate`` scores.

    Attributes:
        sensor: The probed BioTac.
        folds: Press folds of the cross validation (>= 3: the degree and alphas of a held-out
            fold are chosen over the others, leave one out).
        seed: Seed of the press folds.
        degrees: Polynomial degrees tried (1..4).
        ridge_alphas: Ridge penalties tried (finite, > 0; at most ``MAX_RIDGE_ALPHAS``).
        min_force_n: Least force of a sample and press threshold (N; the lab's 0.1 N, so the
            force model reaches down toward contact).
        max_force_n: Upper end of the force model's fitting range (N; pdc saturates near 2 N,
            thesis 3.5.2); the contact model uses every force.
        max_offset_mm: Samples whose probe tip is farther off the skin are dropped (mm).
        max_fit_samples: Samples the fits use at most (every k-th beyond it; every sample is
            still predicted and scored held out).
    """

    sensor: str = "ff"
    folds: int = 5
    seed: int = 0
    degrees: tuple[int, ...] = (1, 2)
    ridge_alphas: tuple[float, ...] = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)
    min_force_n: float = 0.1
    max_force_n: float = 2.0
    max_offset_mm: float = 5.0
    max_fit_samples: int = 30_000

    def __post_init__(self) -> None:
        if not isinstance(self.sensor, str) or not self.sensor:
            raise OptionError("sensor", "must be a sensor id such as ff")
        check_int_at_least("max_fit_samples", self.max_fit_samples, 1000)
        check_int_at_least("folds", self.folds, 3)
        if self.folds > 20:
            raise OptionError("folds", f"must be at most 20, not {self.folds}")
        check_int_at_least("seed", self.seed, 0)
        degrees = tuple(self.degrees)
        for d in degrees:
            if isinstance(d, bool) or not isinstance(d, int) or not 1 <= d <= 4:
                raise OptionError("degrees", f"must be integers in 1..4, not {d!r}")
        if not degrees:
            raise OptionError("degrees", "must name at least one degree")
        object.__setattr__(self, "degrees", tuple(sorted(set(degrees))))
        alphas = tuple(self.ridge_alphas)
        for a in alphas:
            if (isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a)
                    or a <= 0):
                raise OptionError("ridge_alphas", f"must be finite numbers > 0, not {a!r}")
        if not alphas or len(set(alphas)) > MAX_RIDGE_ALPHAS:
            raise OptionError("ridge_alphas", f"must hold 1 to {MAX_RIDGE_ALPHAS} values, not "
                                              f"{len(set(alphas))}")
        object.__setattr__(self, "ridge_alphas", tuple(sorted({float(a) for a in alphas})))
        check_positive(min_force_n=self.min_force_n, max_force_n=self.max_force_n,
                       max_offset_mm=self.max_offset_mm)
        if self.max_force_n <= self.min_force_n:
            raise OptionError("max_force_n", f"{self.max_force_n:g} N must be above "
                                             f"min_force_n {self.min_force_n:g} N")


GRASP_OBJECTS = ("soft", "rigid", "fragile")
"""Objects of ``simulate-grasp`` (``grasp.plant.OBJECTS``)."""
GRASP_ESTIMATORS = ("idw", "learned")
"""Force estimators of the grasp: eq. 3.14 at the estimated contact, or the learned model."""
MAX_GRASP_DURATION_S = 120.0
"""Longest simulated grasp (s): the 1 kHz loop keeps every cycle's state in memory."""


def _two_fingers(value: Any) -> tuple[str, str]:
    """The (first finger, thumb) pair of the grasp options, checked."""
    fingers = tuple(str(f) for f in value)
    if len(fingers) != 2 or fingers[0] == fingers[1] or not all(fingers):
        raise OptionError("fingers", f"must be two different sensor ids such as ff,th, not "
                                     f"{','.join(fingers) or '(none)'}")
    return fingers[0], fingers[1]


@dataclass(frozen=True)
class SimulateGraspOptions:
    """Options of ``simulate_grasp_job`` (``biotac-calib simulate-grasp``).

    Attributes:
        target_force_n: Grip force to hold (N), from the calibrated estimate; None with
            ``target_pdc``.
        target_pdc: Grip target in normalized pdc counts instead, as the thesis ran it (no
            force calibration needed; the held force is then not verified in newtons).
        estimator: ``idw`` (eq. 3.14 at the estimated contact) or ``learned``.
        object: ``soft``, ``rigid`` or ``fragile``.
        cold_start: The sensors are powered on when the simulation starts (warm-up drift);
            otherwise they have been on for an hour.
        seed: Seed of the grasp (contact points, press-to-press gains, noise).
        hand_seed: Seed of the simulated BioTacs (the hand the calibration describes; the
            built-in samples' hand is seed 0).
        duration_s: Simulated time (s).
        close_at_s: When the gripper command goes from open (1) to closed (0) (s).
        release_at_s: When it goes back to open (s; None: the grasp holds to the end). With a
            release the verification also asks both sensors to be back at idle (contact() and
            the normalization's state) within ``idle_within_s``.
        idle_within_s: See ``release_at_s`` (s).
        tolerance_rel: Band around the target that counts as settled (fraction).
        max_displacement_mm: Object displacement that fails the verification (mm).
        fingers: The calibration's sensors that the simulated first finger and thumb use
            (a Penn hand's ``bt1``, ``bt2``, say).
    """

    target_force_n: float | None = 1.0
    target_pdc: float | None = None
    estimator: str = "idw"
    object: str = "soft"
    cold_start: bool = False
    seed: int = 0
    hand_seed: int = 0
    duration_s: float = 5.0
    close_at_s: float = 0.5
    release_at_s: float | None = None
    idle_within_s: float = 3.0
    tolerance_rel: float = 0.10
    max_displacement_mm: float = 2.0
    fingers: tuple[str, str] = ("ff", "th")

    def __post_init__(self) -> None:
        object.__setattr__(self, "fingers", _two_fingers(self.fingers))
        if (self.target_force_n is None) == (self.target_pdc is None):
            raise OptionError("target_force_n", f"and {param('target_pdc')} exclude each other: "
                                                "give exactly one")
        if self.target_force_n is not None:
            check_positive(target_force_n=self.target_force_n)
            if self.target_force_n > 10.0:
                raise OptionError("target_force_n", "must be at most 10 N (the BioTac's range)")
        if self.target_pdc is not None:
            check_positive(target_pdc=self.target_pdc)
            if self.target_pdc > 1000.0:
                raise OptionError("target_pdc", "must be at most 1000 counts")
        if self.estimator not in GRASP_ESTIMATORS:
            raise OptionError("estimator", f"must be one of {', '.join(GRASP_ESTIMATORS)}, not "
                                           f"{self.estimator!r}")
        if self.object not in GRASP_OBJECTS:
            raise OptionError("object", f"must be one of {', '.join(GRASP_OBJECTS)}, not "
                                        f"{self.object!r}")
        check_int_at_least("seed", self.seed, 0)
        check_int_at_least("hand_seed", self.hand_seed, 0)
        check_positive(duration_s=self.duration_s, tolerance_rel=self.tolerance_rel,
                       max_displacement_mm=self.max_displacement_mm)
        if self.duration_s > MAX_GRASP_DURATION_S:
            raise OptionError("duration_s", f"must be at most {MAX_GRASP_DURATION_S:g} s")
        if not (isinstance(self.close_at_s, (int, float)) and math.isfinite(self.close_at_s)
                and self.close_at_s >= 0.0):
            raise OptionError("close_at_s", "must be a time >= 0 (s)")
        if self.duration_s < self.close_at_s + 1.0:
            raise OptionError("duration_s", f"must be at least {self.close_at_s + 1.0:g} s (1 s "
                                            f"after the gripper closes at {self.close_at_s:g} s)")
        if self.tolerance_rel >= 1.0:
            raise OptionError("tolerance_rel", "must be below 1")
        check_positive(idle_within_s=self.idle_within_s)
        if self.release_at_s is not None and not (
                isinstance(self.release_at_s, (int, float)) and math.isfinite(self.release_at_s)
                and self.close_at_s + 1.0 <= self.release_at_s
                <= self.duration_s - self.idle_within_s):
            raise OptionError("release_at_s", f"must be at least 1 s after the gripper closes "
                                              f"({self.close_at_s:g} s) and "
                                              f"{self.idle_within_s:g} s before the end "
                                              f"({param('duration_s')})")

    @property
    def force_mode(self) -> bool:
        """Whether the target is a force in newtons (else pdc counts)."""
        return self.target_force_n is not None

    @property
    def target(self) -> float:
        """The target in its unit (N or pdc counts)."""
        value = self.target_force_n if self.target_force_n is not None else self.target_pdc
        assert value is not None
        return float(value)


@dataclass(frozen=True)
class ReplayGraspOptions:
    """Options of ``replay_grasp_job`` (``biotac-calib replay-grasp``).

    Attributes:
        fingers: The two grasping fingers (first finger, thumb).
        estimator: Force estimate of the fingers that have one (``idw`` or ``learned``).
        target_force_n: Grip target of the offline controller (N), for the efforts it would
            have commanded.
        hold_band_rel: The grip counts as held once it has stayed within this fraction of
            its mean over 0.3 s, and until it has been beyond twice that for 0.3 s.
    """

    fingers: tuple[str, str] = ("ff", "th")
    estimator: str = "idw"
    target_force_n: float = 1.0
    hold_band_rel: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "fingers", _two_fingers(self.fingers))
        if self.estimator not in GRASP_ESTIMATORS:
            raise OptionError("estimator", f"must be one of {', '.join(GRASP_ESTIMATORS)}, not "
                                           f"{self.estimator!r}")
        check_positive(target_force_n=self.target_force_n, hold_band_rel=self.hold_band_rel)
