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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
        self.config = config
        self._on = float(config.on_counts)
        self._off = float(config.off_counts)
        self._onset_n = int(config.onset_samples)
        self._release_n = int(config.release_samples)
        self._hold = int(config.min_contact_samples)
        self.contact = False
        self._above = self._below = self._age = 0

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
