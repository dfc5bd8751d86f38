"""contact(): the controller's low-latency touch detector on the normalized (tared) pdc.

Hysteresis on the tared pdc of ``normalize`` (3.2.3): contact begins when the tared pdc has been
``>= on_counts`` for ``onset_samples`` samples in a row and ends when it has been
``< off_counts`` for ``release_samples`` samples in a row (``0 < off_counts < on_counts``),
but not before the contact is ``min_contact_samples`` old. A negative tared pdc (situation 6,
after a falsely assumed idle state) is never contact: it ends a contact at once, whatever its
age or the release count. Between the thresholds the state holds; a stream starts without
contact.

Why the minimum duration: when a checkpoint falls into the first samples of a touch and its
history passes the idle check (the history mean, not the current sample, is held to PDC_TH),
the state machine re-takes its offset with a few counts of the touch in it; the tared pdc drops
to 0 for one to three samples while the force keeps rising (3-5 % of the simulated grasps'
presses). Holding a new contact for 50 ms bridges that without delaying any release that
comes later than that.

This is not the normalization state machine's state (``ReplayResult.contact``,
``PipelineSample.state_contact``): that one decides only at checkpoints (every SKIP = 25
samples) and ends a contact only with the offset reset after a full idle history (HISTORY * SKIP
= 125 samples), so it is up to 250 ms late at an onset and >= 1.25 s late at a release, and it
can miss a tap that falls between checkpoints. The state machine still owns the offset:
contact() only reads the tared pdc it gives. docs/pipeline.md ("contact() and the state
machine's contact state") has the measurements behind the defaults.

``contact_states`` is the batch form (vectorized; a loop over contacts, not samples),
``ContactDetector`` the streaming one (one sample per call); both give the same states.
``contact_intervals`` turns states into (onset, release) times.

Thresholds from the sensor's own noise (issue 22): the defaults are about 5 standard deviations
of the built-in sensor's idle tared pdc (2.25 counts at 0.44), so a noisier sensor crosses them
while nothing touches it. ``idle_noise_counts`` measures that standard deviation on the
samples the normalization state machine calls idle (not within ``IDLE_GUARD_S`` before one of
its contact onsets, which come late; trimmed at ``TRIM_SIGMAS``), and ``contact_config_for_noise``
gives ``on_counts = max(default, ON_SIGMAS * sigma)`` with ``off_counts`` in the defaults' ratio
(2/3 of it). The defaults are a floor: a quieter sensor keeps them (lower thresholds would only
see touches earlier than the 0.05 N the truth counts from; the onsets are already -10 ms in the
median), so the built-in sensor keeps its behaviour unless it measures noisier than 0.45 counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from biotac_calib.core.errors import OptionError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class ContactConfig:
    """Thresholds of contact() (counts of tared pdc) and its debounce (samples).

    Attributes:
        on_counts: Tared pdc at or above which a contact begins.
        off_counts: Tared pdc below which a contact ends; in (0, ``on_counts``).
        onset_samples: Samples in a row at or above ``on_counts`` an onset needs (1: the
            first one decides).
        release_samples: Samples in a row below ``off_counts`` a release needs (1: the
            first one decides).
        min_contact_samples: Samples after its onset before a contact can end by
            ``off_counts`` (0: none); a negative tared pdc ends it at any age.
    """

    on_counts: float = 2.25
    off_counts: float = 1.5
    onset_samples: int = 1
    release_samples: int = 1
    min_contact_samples: int = 5

    def __post_init__(self) -> None:
        for name in ("on_counts", "off_counts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise OptionError(name, f"must be a finite number of counts, not {v!r}")
            if v <= 0:
                raise OptionError(name, f"must be > 0 counts (a tared pdc of 0 is idle), not {v:g}")
        if not self.off_counts < self.on_counts:
            raise OptionError("off_counts", f"{self.off_counts:g} must be below on_counts "
                                            f"{self.on_counts:g} (the hysteresis band)")
        for name, low in (("onset_samples", 1), ("release_samples", 1),
                          ("min_contact_samples", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not low <= v <= 100:
                raise OptionError(name, f"must be an integer in {low}..100 samples, not {v!r}")


DEFAULT_CONTACT = ContactConfig()
"""The defaults, chosen from the simulator's and the Penn recordings' pdc (docs/pipeline.md)."""

ON_SIGMAS = 5.0
"""``on_counts`` in standard deviations of the idle tared pdc (the defaults: 2.25 / 0.44)."""
TRIM_SIGMAS = 5.0
"""Idle samples farther than this many standard deviations from the median are left out of
the noise (a touch the guard missed); repeated until none is."""
IDLE_GUARD_S = 0.5
"""Idle samples this long before a state-machine contact onset are left out (the state
machine flags a touch up to 270 ms after it began)."""
MIN_IDLE_SAMPLES = 100
"""Fewer idle samples than this give no noise figure (the defaults are used)."""


def idle_samples(state_contact: npt.ArrayLike, *, guard_samples: int) -> BoolArray:
    """The samples the normalization state machine calls idle, but the ``guard_samples``
    before each of its contact onsets (a touch is under way there before it flags it).

    Args:
        state_contact: The state machine's contact state (``ReplayResult.contact``), n.
        guard_samples: Samples left out before each onset (``IDLE_GUARD_S`` at the rate).
    """
    st = np.asarray(state_contact, dtype=bool).reshape(-1)
    idle = ~st
    onsets = np.flatnonzero(np.diff(st.astype(np.int8), prepend=np.int8(0)) == 1)
    if onsets.size and guard_samples > 0:
        # a sample is left out when an onset follows within guard_samples
        cover = np.zeros(st.size + 1, dtype=np.int64)
        np.add.at(cover, np.maximum(onsets - guard_samples, 0), 1)
        np.add.at(cover, onsets, -1)
        idle &= np.cumsum(cover[:-1]) == 0
    return idle


def idle_noise_counts(normalized_pdc: npt.ArrayLike, idle: npt.ArrayLike, *,
                      min_samples: int = MIN_IDLE_SAMPLES) -> float | None:
    """Standard deviation of the tared pdc over the ``idle`` samples (counts), trimmed.

    The deviation is taken about the median; samples beyond ``TRIM_SIGMAS`` of it are left
    out until none is (a touch among the idle samples), so a stray press does not count as
    noise. Not the MAD: tared pdc takes few distinct values on a quiet sensor (integer raw
    counts through the EMA), where the MAD reads a third of the standard deviation.

    Args:
        normalized_pdc: Tared pdc, n.
        idle: n booleans, True where nothing touches (``idle_samples``).
        min_samples: Fewest finite idle samples for a figure.

    Returns:
        The standard deviation, or None with fewer than ``min_samples`` finite idle samples.
    """
    x = np.asarray(normalized_pdc, dtype=np.float64).reshape(-1)
    keep = np.asarray(idle, dtype=bool).reshape(-1) & np.isfinite(x)
    v = x[keep]
    for _ in range(20):
        if v.size < min_samples:
            return None
        med = float(np.median(v))
        sigma = float(np.sqrt(np.mean((v - med) ** 2)))
        inside = np.abs(v - med) <= TRIM_SIGMAS * sigma
        if inside.all():
            break
        v = v[inside]
    return sigma


def contact_config_for_noise(noise_counts: float | None,
                             base: ContactConfig = DEFAULT_CONTACT) -> ContactConfig:
    """contact()'s thresholds for a sensor whose idle tared pdc has this standard deviation.

    ``on_counts = max(base.on_counts, ON_SIGMAS * noise_counts)``, ``off_counts`` in the
    ratio of ``base``'s (2/3 with the defaults); the debounce is ``base``'s. ``base`` is a
    floor, so the built-in sensor (0.40-0.49 counts) keeps or nearly keeps the defaults and a
    quieter one keeps them. None (no noise figure) gives ``base``.

    Raises:
        OptionError: A noise that is not a finite number >= 0 (``noise_counts``).
    """
    if noise_counts is None:
        return base
    sigma = noise_counts
    if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not (
            math.isfinite(sigma) and sigma >= 0):
        raise OptionError("noise_counts", f"must be a finite number of counts >= 0, not "
                                          f"{sigma!r}")
    on = ON_SIGMAS * float(sigma)
    if on <= base.on_counts:
        return base
    on = round(on, 3)
    return replace(base, on_counts=on,
                   off_counts=round(on * base.off_counts / base.on_counts, 3))


def _run_lengths(b: BoolArray) -> IntArray:
    """Per sample, how many samples in a row up to and including it are True."""
    idx = np.arange(b.size, dtype=np.int64)
    last_false = np.maximum.accumulate(np.where(b, np.int64(-1), idx))
    return idx - last_false


def contact_states(normalized_pdc: npt.ArrayLike, config: ContactConfig = DEFAULT_CONTACT
                   ) -> BoolArray:
    """contact() for every sample of a tared pdc series.

    Onset and release candidates are vectorized (run lengths); only the contacts are walked
    (each one's onset is the first onset candidate after the previous release, its release
    the first release candidate ``min_contact_samples`` or more after its onset, or the first
    negative sample after it if that comes sooner).

    Args:
        normalized_pdc: Tared pdc, n (``ReplayResult.normalized_pdc``).
        config: Thresholds and debounce.

    Returns:
        n booleans, True = contact; equal to ``ContactDetector.step`` sample by sample.
    """
    x = np.asarray(normalized_pdc, dtype=np.float64).reshape(-1)
    n = x.size
    out = np.zeros(n, dtype=bool)
    if n == 0:
        return out
    # both cannot hold at one sample: x >= on_counts > off_counts > x
    onsets = np.flatnonzero(_run_lengths(x >= config.on_counts) >= config.onset_samples)
    releases = np.flatnonzero(_run_lengths(x < config.off_counts) >= config.release_samples)
    negative = np.flatnonzero(x < 0)
    hold = max(1, config.min_contact_samples)
    pos = 0
    while True:
        k = int(np.searchsorted(onsets, pos))
        if k == onsets.size:
            break
        start = int(onsets[k])
        j = int(np.searchsorted(releases, start + hold))
        m = int(np.searchsorted(negative, start + 1))
        stop = min(int(releases[j]) if j < releases.size else n,
                   int(negative[m]) if m < negative.size else n)
        out[start:stop] = True
        pos = stop
    return out


class ContactDetector:
    """contact() one sample at a time (the controller's form of ``contact_states``).

    Args:
        config: Thresholds and debounce.
    """

    __slots__ = ("_above", "_age", "_below", "_hold", "_off", "_on", "_onset_n",
                 "_release_n", "config", "contact")

    def __init__(self, config: ContactConfig = DEFAULT_CONTACT) -> None:
        self.contact = False
        self._above = self._below = self._age = 0
        self.configure(config)

    @classmethod
    def for_noise(cls, noise_counts: float | None) -> ContactDetector:
        """A detector with thresholds for this idle noise (``contact_config_for_noise``)."""
        return cls(contact_config_for_noise(noise_counts))

    def configure(self, config: ContactConfig) -> None:
        """Use ``config`` from the next sample on, keeping the state and the counts (a
        controller that measured the sensor's idle noise after it started)."""
        self.config = config
        self._on = float(config.on_counts)
        self._off = float(config.off_counts)
        self._onset_n = int(config.onset_samples)
        self._release_n = int(config.release_samples)
        self._hold = int(config.min_contact_samples)

    def reset(self) -> None:
        """Back to the start: no contact, no counts."""
        self.contact = False
        self._above = self._below = self._age = 0

    def step(self, normalized_pdc: float) -> bool:
        """The state after this sample's tared pdc (True = contact)."""
        x = normalized_pdc
        # samples in a row on each side of the band (a NaN is on neither)
        self._above = self._above + 1 if x >= self._on else 0
        self._below = self._below + 1 if x < self._off else 0
        if not self.contact:
            if self._above >= self._onset_n:
                self.contact = True
                self._age = 0
        else:
            self._age += 1
            if x < 0 or (self._below >= self._release_n and self._age >= self._hold):
                self.contact = False
        return self.contact


def contact_intervals(states: npt.ArrayLike, t_ns: npt.ArrayLike
                      ) -> list[tuple[int, int | None]]:
    """Contact intervals as (onset_ns, release_ns) sample times.

    ``onset_ns`` is the time of the first contact sample, ``release_ns`` that of the first
    sample without contact after it (None when the series ends in contact).

    Args:
        states: n booleans (``contact_states``).
        t_ns: n sample times.
    """
    c = np.asarray(states, dtype=bool).reshape(-1)
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    if c.shape != t.shape:
        raise ValueError(f"states has {c.size} samples, t_ns {t.size}")
    if c.size == 0:
        return []
    d = np.diff(c.astype(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts = np.flatnonzero(d == 1)
    stops = np.flatnonzero(d == -1)
    return [(int(t[a]), int(t[b]) if b < t.size else None)
            for a, b in zip(starts.tolist(), stops.tolist(), strict=True)]
