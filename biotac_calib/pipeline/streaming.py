"""The preprocessing pipeline of ``replay`` for one sensor, one sample at a time (a runtime node).

``StreamingPipeline.step`` runs the stages of fig. 3.6 on each new sample: eq. 3.6
temperature subtraction -> EMA (eq. 3.7) -> the normalization state machine (3.2.3) ->
the calibration stage. It reproduces ``replay`` sample by sample, bitwise: each stage does the
same float64 operations in the same order as the vectorized code, namely

* eq. 3.6: ``e - alpha * tdc`` (one product, one difference);
* the EMA follows ``scipy.signal.lfilter``'s recursion, not the textbook loop: lfilter starts
  from the state ``(1 - a) x_0``, so its internal first value is ``(1 - a) x_0 + a x_0`` (which
  can be 1 ulp off ``x_0``), and ``ema`` only overwrites the first *output* with ``x_0``; the
  later outputs descend from the internal value, so this class keeps both;
* the history check is ``mean(raw filtered pdc at the pushes) - offset pdc < PDC_TH`` as
  ``normalize`` computes it (``normalize_reference`` averages tared values, which can differ in
  the last bit): a sequential sum over a partial history, numpy's pairwise sum (sequential
  below 8 values, 8 interleaved partial sums from 8 on) over a full one.

The calibration stage takes ``CalibrationStep`` callables as ``replay`` does and calls them on
1 x k arrays, which is correct for any step but slow for the electrode calibration (its
``values`` rebuilds 19 polynomials per call: 2-4 ms for a polynomial section, 0.3-0.6 ms for
the minimum method). ``sample_steps_from_sections`` gives the same steps with a per-sample fast
path (``SampleStep.sample``, ~12 us) that ``step`` uses instead.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from biotac_calib.options.pipeline_config import DEFAULT_CONFIG, PipelineConfig
from biotac_calib.pipeline.calibration_stage import CalibrationStep
from biotac_calib.pipeline.temperature_stage import check_alpha

FloatArray = npt.NDArray[np.float64]


def _numpy_sum(values: list[float], lo: int, n: int) -> float:
    """numpy's pairwise sum of ``values[lo:lo + n]``, the same additions in the same order
    (``np.add.reduce`` of float64: sequential below 8 values, else 8 interleaved partial sums
    combined as a tree plus a sequential rest, halves above 128 values)."""
    if n < 8:
        total = 0.0
        for i in range(lo, lo + n):
            total += values[i]
        return total
    if n <= 128:
        r = values[lo:lo + 8]
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += values[lo + i + j]
            i += 8
        total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for k in range(lo + i, lo + n):
            total += values[k]
        return total
    half = n // 2
    half -= half % 8
    return _numpy_sum(values, lo, half) + _numpy_sum(values, lo + half, n - half)


class PipelineSample(NamedTuple):
    """One sample through the pipeline (a NamedTuple: cheap to build 100 times a second).

    Attributes:
        normalized_electrodes: Tared electrodes (3.2.3), k float64 (a fresh array).
        normalized_pdc: Tared pdc.
        calibrated_electrodes: After the calibration stage, k float64; the very
            array of ``normalized_electrodes`` when there are no steps (as in ``replay``).
        calibrated_pdc: After the calibration stage.
        state_contact: The normalization state machine's state (True = contact / not idle);
            decided at checkpoints only, see ``biotac_calib.pipeline.contact_detector`` for a fast one.
        offset_reset: The offset was re-taken at this sample (automatic or manual; the
            initial offset of the first sample is not a reset, as in ``replay``).
        auto_reset: That re-take was the automatic reset of a stuck offset
            (``PipelineConfig.auto_reset_pushes``; a manual reset at the same sample is not).
    """

    normalized_electrodes: FloatArray
    normalized_pdc: float
    calibrated_electrodes: FloatArray
    calibrated_pdc: float
    state_contact: bool
    offset_reset: bool
    auto_reset: bool = False


@runtime_checkable
class SampleStep(Protocol):
    """A calibration step that also has a fast path for one sample.

    Called with arrays it is a ``CalibrationStep`` (``replay`` takes it); ``sample`` must give
    what the array call gives for a 1 x k input.
    """

    def __call__(self, electrodes: FloatArray, pdc: FloatArray) -> tuple[FloatArray, FloatArray]:
        ...

    def sample(self, electrodes: FloatArray, pdc: float) -> tuple[FloatArray, float]:
        ...


class ElectrodeSampleStep:
    """The ``electrodes`` section's calibration step (3.4.4) with a per-sample fast path.

    The array call is ``pipeline.electrodes.electrode_step(section)`` itself. ``sample``
    evaluates the same rule for one sample in plain floats (on 19 values that is ~2x faster
    than numpy's per-call overhead) with the same float64 operations: the factors are
    ``ElectrodeCalibration.factors()``; numpy's ``Polynomial.__call__`` maps x by
    ``off + scl * x`` (``polyutils.mapparms(domain, window)``) and runs Horner's scheme from
    ``c[-1] + x * 0``, repeated here term by term. Equality with the array path is tested
    (bitwise).

    Args:
        section: A sensor's ``electrodes`` section.

    Raises:
        CalibrationFileError: A malformed section.
    """

    def __init__(self, section: Mapping[str, Any]) -> None:
        from biotac_calib.pipeline.electrode_stage import N_ELECTRODES, electrode_step, from_section

        cal = from_section(section)
        self._batch = electrode_step(section)
        self._n = N_ELECTRODES
        factor = cal.factors().tolist()
        # per electrode: (scale when not pressed, pressed rule or None)
        rules: list[tuple[float, tuple[Any, ...] | None]] = []
        for i in range(N_ELECTRODES):
            if not cal.calibrated[i]:
                rules.append((factor[i], None))
            elif cal.polynomial:
                lo, hi = float(cal.domain[i, 0]), float(cal.domain[i, 1])
                old_len = hi - lo
                off = (hi * -1.0 - lo * 1.0) / old_len  # mapparms((lo, hi), (-1, 1))
                scl = 2.0 / old_len
                desc = [float(c) for c in cal.coef[i][::-1]]  # highest power first
                rules.append((factor[i], (lo, hi, off, scl, desc[0], tuple(desc[1:]))))
            else:
                rules.append((factor[i], (abs(float(cal.minima[i])),)))
        self._rules = tuple(rules)
        self._polynomial = cal.polynomial

    def __call__(self, electrodes: FloatArray, pdc: FloatArray) -> tuple[FloatArray, FloatArray]:
        return self._batch(electrodes, pdc)

    def sample(self, electrodes: FloatArray, pdc: float) -> tuple[FloatArray, float]:
        """The calibrated values of one sample's normalized electrodes; pdc passes through."""
        if electrodes.shape != (self._n,):
            # the array path raises the section's own message for a sensor of another size
            out, _ = self._batch(electrodes[None, :], np.array([pdc]))
            return out[0], pdc
        values = []
        poly = self._polynomial
        for x, (factor, rule) in zip(electrodes.tolist(), self._rules, strict=True):
            if rule is None or not x < 0:
                values.append(x * factor)
            elif poly:
                lo, hi, off, scl, top, rest = rule
                u = off + scl * (lo if x < lo else hi if x > hi else x)  # np.clip, then map
                acc = top + u * 0
                for c in rest:
                    acc = c + acc * u
                values.append(-(acc if acc > 0.0 else 0.0))
            else:
                values.append(x / rule[0])
        return np.array(values), pdc


def sample_steps_from_sections(sections: Mapping[str, Any] | None) -> list[CalibrationStep]:
    """``calibrate.steps_from_sections`` with per-sample fast paths (``SampleStep``).

    The steps give ``replay`` the same arrays as ``steps_from_sections`` (they are its steps
    underneath) and give ``StreamingPipeline`` the same values 50-300x faster per sample.

    Raises:
        CalibrationFileError: A malformed ``electrodes`` section.
    """
    if not sections or sections.get("electrodes") is None:
        return []
    return [ElectrodeSampleStep(sections["electrodes"])]


class StreamingPipeline:
    """``replay``'s pipeline for one sensor, fed one sample at a time.

    ``step(electrodes, pdc, tdc, t_ns)`` gives what ``replay`` gives at that sample (tested
    bitwise on synthetic and real recordings). Manual offset resets: ``reset()`` (the
    runtime's reset service: the offset is re-taken at the next sample, after its checkpoint
    work) and ``config.manual_resets_ns`` (each at the first sample whose ``t_ns`` is at or
    after it, as ``replay`` does; ``step`` then needs ``t_ns``). The automatic reset of a stuck
    offset (``config.auto_reset_pushes``) keeps ``normalize``'s count push by push
    (``PipelineSample.auto_reset``).

    Args:
        alpha: Temperature coefficients (counts per tdc count), one per electrode; None skips
            eq. 3.6.
        config: Filter and normalization settings.
        calibration_steps: Steps of the calibration stage (identity when empty), as for
            ``replay``; those with a ``sample`` method (``sample_steps_from_sections``) run it.
        n_electrodes: Electrodes per sample (19; 24 for a BioTac SP).
    """

    def __init__(
        self,
        *,
        alpha: npt.ArrayLike | None,
        config: PipelineConfig = DEFAULT_CONFIG,
        calibration_steps: Sequence[CalibrationStep] = (),
        n_electrodes: int = 19,
    ) -> None:
        k = int(n_electrodes)
        if k < 1:
            raise ValueError(f"n_electrodes must be >= 1, not {n_electrodes}")
        self._k = k
        self._shape = (k,)
        self._alpha = None if alpha is None else check_alpha(alpha, k)
        self.config = config
        self._steps = tuple(calibration_steps)
        self._sample_fns = tuple(s.sample if isinstance(s, SampleStep) else None
                                 for s in self._steps)
        self._a = float(config.ema_alpha)
        self._c = 1.0 - self._a
        self._skip = int(config.skip)
        self._history_len = int(config.history)
        self._thr_p = float(config.pdc_threshold)
        self._thr_e = float(config.electrode_threshold)
        self._auto_k = int(config.auto_reset_pushes)
        self._manual_ns = config.manual_resets_ns
        self._cv = np.full(k, self._c)
        self._av = np.full(k, self._a)
        # the EMA state and the offset: replaced, never written into (samples may share them)
        self._ema_e: FloatArray = np.zeros(k)
        self._off_e: FloatArray = np.zeros(k)
        self._history: deque[float] = deque(maxlen=self._history_len)
        self._clear()

    def _clear(self) -> None:
        self._n = 0
        self._countdown = self._skip
        self._ema_p = 0.0
        self._off_p = 0.0
        self._offset_index = 0
        self._history.clear()
        self._state = False
        self._stuck = 0
        self._reset_pending = False
        self._manual_next = 0

    def restart(self) -> None:
        """Forget every sample: the next one is a stream's first (offset, EMA start)."""
        self._clear()

    def reset(self) -> None:
        """The runtime's reset service: re-take the offset at the next sample (a manual reset)."""
        self._reset_pending = True

    @property
    def n_samples(self) -> int:
        """Samples stepped so far."""
        return self._n

    @property
    def offset_index(self) -> int:
        """The sample (0-based count) whose values are the offset in force."""
        return self._offset_index

    def step(self, electrodes: npt.ArrayLike, pdc: float, tdc: float,
             t_ns: int | None = None) -> PipelineSample:
        """One raw sample through the pipeline.

        Args:
            electrodes: k raw electrode counts.
            pdc: Raw pdc counts.
            tdc: Raw tdc counts.
            t_ns: The sample's time (same clock as ``config.manual_resets_ns``); needed only
                when the config has manual resets.

        Returns:
            The sample's normalized and calibrated values, state and whether the offset was
            re-taken here.
        """
        x = (electrodes.astype(np.float64) if isinstance(electrodes, np.ndarray)
             else np.array(electrodes, dtype=np.float64))
        if x.shape != self._shape:
            raise ValueError(f"electrodes must be {self._k} values, got shape {x.shape}")
        p = float(pdc)
        a = self._alpha
        if a is not None:
            x = x - a * float(tdc)
        i = self._n
        if i == 0:
            # ema(): EMA_0 = x_0 exactly; lfilter's own state goes on from c x_0 + a x_0
            filt_e, filt_p = x, p
            self._ema_e = self._cv * x + self._av * x
            self._ema_p = self._c * p + self._a * p
            self._off_e = x
            self._off_p = p
        elif self._a == 1.0:
            filt_e, filt_p = x, p
        else:
            # scalar * vector as vector * vector: the same products, without the scalar's
            # conversion on every call
            self._ema_e = filt_e = self._cv * self._ema_e + self._av * x
            self._ema_p = filt_p = self._c * self._ema_p + self._a * p
        tared = filt_e - self._off_e
        tared_p = filt_p - self._off_p

        reset = auto = False
        self._countdown -= 1
        if self._countdown == 0:
            self._countdown = self._skip
            h = self._history
            h.append(filt_p)
            full = len(h) == self._history_len
            if full and self._history_len >= 8:
                total = _numpy_sum(list(h), 0, len(h))
            else:
                total = 0.0
                for v in h:
                    total += v
            pdc_ok = total / len(h) - self._off_p < self._thr_p
            ok = pdc_ok and self._range(tared) < self._thr_e
            if not ok:
                self._state = True
            elif full:
                reset = True
            if full and self._auto_k:
                # a stuck offset: the pdc is back at rest, the electrodes are not
                self._stuck = self._stuck + 1 if pdc_ok and not ok else 0
                if self._stuck >= self._auto_k:
                    reset = auto = True
        if self._reset_pending:
            self._reset_pending = False
            reset = True
            auto = False
        if self._manual_ns:
            if t_ns is None:
                raise ValueError("manual resets need the sample times t_ns")
            m = self._manual_next
            while m < len(self._manual_ns) and self._manual_ns[m] <= t_ns:
                m += 1
                reset = True
                auto = False
            self._manual_next = m
        if reset:
            # the offset is this filtered sample from here on; replay's output is x - x here
            self._off_e = filt_e
            self._off_p = filt_p
            tared = filt_e - filt_e
            tared_p = filt_p - filt_p
            self._history.clear()
            self._state = False
            self._stuck = 0
            self._offset_index = i
        self._n = i + 1

        cal_e, cal_p = tared, tared_p
        if self._steps:
            cal_e, cal_p = self._calibrate(tared, tared_p)
        return PipelineSample(tared, tared_p, cal_e, cal_p, self._state, reset, auto)

    def _calibrate(self, e: FloatArray, p: float) -> tuple[FloatArray, float]:
        for step, sample in zip(self._steps, self._sample_fns, strict=True):
            if sample is not None:
                e, p = sample(e, p)
            else:
                ea, pa = step(e[None, :], np.array([p]))
                e, p = np.asarray(ea, dtype=np.float64)[0], float(np.asarray(pa)[0])
        return e, p

    @staticmethod
    def _range(tared: FloatArray) -> float:
        """max - min over the electrodes (Python's on a list: ~3x faster than numpy's on 19
        values, the same element picked for finite values, which counts and alpha give)."""
        v = tared.tolist()
        return max(v) - min(v)
