"""Data quality of a recording's streams: saturated counts and non-finite wrench samples.

A BioTac count is a 12-bit ADC value: an electrode or pdc at 0 or 4095 is at a rail of the
converter (saturated), so its true value is unknown; a sensor whose electrodes are stuck there
(a broken channel, a press beyond the range) would otherwise be fitted as if the rail were the
value. Ingest has already left out counts outside 0..4095 (corrupt samples); what reaches here
is in range, and the rails are what this module finds.

The fits leave saturated samples out and count them (``fit.samples.probe_samples``,
``fit.temperature``); the commands print ``quality_notes`` (sensor, channel, time span,
count). Non-finite F/T samples are dropped by the ground truth (``groundtruth.truth``);
``wrench_notes`` says how many.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from biotac_calib.ingest.recording import Recording, SensorStream, Wrench

BoolArray = npt.NDArray[np.bool_]

RAILS = (0, 4095)
"""The two ends of the 12-bit range: a count there is saturated."""
MAX_SPANS_SHOWN = 3
"""Spans a warning lists before it says how many more there are."""
MAX_GROUPS_SHOWN = 4
"""Channel groups of one sensor a warning lists one by one."""


@dataclass(frozen=True)
class SaturatedSpan:
    """A run of consecutive samples with one channel of a sensor at a rail.

    Attributes:
        sensor_id: The sensor.
        channel: ``e1`` .. ``e19`` (``e24``) or ``pdc``.
        level: The rail, 0 or 4095.
        first, last: First and last sample index (inclusive).
        start_ns, stop_ns: Their stamps.
    """

    sensor_id: str
    channel: str
    level: int
    first: int
    last: int
    start_ns: int
    stop_ns: int

    @property
    def samples(self) -> int:
        """Samples in the span."""
        return self.last - self.first + 1


def channel_names(stream: SensorStream) -> list[str]:
    """The channels checked for saturation: the electrodes (``e1`` ..) and ``pdc``."""
    return [f"e{i + 1}" for i in range(stream.n_electrodes)] + ["pdc"]


def _channels(stream: SensorStream) -> npt.NDArray[np.int16]:
    return np.column_stack([stream.electrodes, stream.pdc]) if len(stream) else np.zeros(
        (0, stream.n_electrodes + 1), np.int16)


def saturated_samples(stream: SensorStream) -> BoolArray:
    """Per sample, whether any electrode or pdc is at a rail (0 or 4095): n."""
    c = _channels(stream)
    return np.asarray(((c <= RAILS[0]) | (c >= RAILS[1])).any(axis=1))


def saturation_spans(stream: SensorStream) -> list[SaturatedSpan]:
    """Every run of samples with a channel at a rail, by channel then time."""
    c = _channels(stream)
    names = channel_names(stream)
    spans: list[SaturatedSpan] = []
    for level in RAILS:
        hit = c <= level if level == RAILS[0] else c >= level
        if not hit.any():
            continue
        for j in np.flatnonzero(hit.any(axis=0)):
            edges = np.diff(np.r_[0, hit[:, j].astype(np.int8), 0])
            for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1,
                            strict=True):
                spans.append(SaturatedSpan(stream.id, names[j], level, int(a), int(b),
                                           int(stream.t_ns[a]), int(stream.t_ns[b])))
    order = {name: k for k, name in enumerate(names)}
    return sorted(spans, key=lambda s: (order[s.channel], s.first, s.level))


def _seconds(t_ns: int, t0_ns: int) -> str:
    return f"{(t_ns - t0_ns) / 1e9:.3f}"


def _channel_list(channels: Sequence[str]) -> str:
    """``e1-e19, pdc`` style: consecutive electrodes as ranges."""
    out: list[str] = []
    run: list[int] = []

    def flush() -> None:
        if run:
            out.append(f"e{run[0]}" if len(run) == 1 else f"e{run[0]}-e{run[-1]}")
            run.clear()

    for ch in channels:
        if ch.startswith("e") and ch[1:].isdigit():
            k = int(ch[1:])
            if run and k != run[-1] + 1:
                flush()
            run.append(k)
        else:
            flush()
            out.append(ch)
    flush()
    return ", ".join(out)


LEFT_OUT = "are left out of the fits"
"""What happens to saturated samples in a fit (the last line of ``saturation_notes``)."""
REPLAYED = "are replayed as recorded (their true values are unknown)"
"""What happens to them in a replay."""


def saturation_notes(stream: SensorStream, *, t0_ns: int | None = None,
                     consequence: str = LEFT_OUT) -> list[str]:
    """Warnings for one sensor's saturated channels: which, at which rail, how many samples,
    when (seconds from ``t0_ns``, default the stream's first sample); channels with the same
    spans share a line; the last line says what the command does with them
    (``consequence``)."""
    spans = saturation_spans(stream)
    if not spans:
        return []
    t0 = int(stream.t_ns[0]) if t0_ns is None else t0_ns
    groups: dict[tuple[tuple[int, int, int], ...], list[str]] = {}
    for ch in dict.fromkeys(s.channel for s in spans):
        key = tuple((s.level, s.first, s.last) for s in spans if s.channel == ch)
        groups.setdefault(key, []).append(ch)
    left_out = int(saturated_samples(stream).sum())
    notes = []
    for key, channels in list(groups.items())[:MAX_GROUPS_SHOWN]:
        levels = " and ".join(str(v) for v in sorted({lv for lv, _, _ in key}))
        count = sum(b - a + 1 for _, a, b in key)
        shown = ", ".join(f"{_seconds(int(stream.t_ns[a]), t0)}..{_seconds(int(stream.t_ns[b]), t0)} s"
                          for _, a, b in key[:MAX_SPANS_SHOWN])
        more = f" and {len(key) - MAX_SPANS_SHOWN} more spans" if len(key) > MAX_SPANS_SHOWN else ""
        notes.append(f"warning: sensor {stream.id} {_channel_list(channels)} saturated (at "
                     f"{levels}) in {count} of {len(stream)} samples, {shown}{more}")
    if len(groups) > MAX_GROUPS_SHOWN:
        rest = [ch for channels in list(groups.values())[MAX_GROUPS_SHOWN:] for ch in channels]
        notes.append(f"warning: sensor {stream.id} {_channel_list(rest)} saturated too, in "
                     "other spans")
    notes.append(f"warning: sensor {stream.id}: {left_out} samples with a saturated count "
                 f"{consequence}")
    return notes


def saturation_summary(recording: Recording) -> list[dict[str, object]]:
    """Every sensor's saturated channels for ``inspect``: per channel and rail, its spans
    (seconds from the recording's start) and its samples; sorted by sensor, channel, rail."""
    t0 = recording.start_ns
    out: list[dict[str, object]] = []
    for sid in sorted(recording.sensors):
        stream = recording.sensors[sid]
        spans = saturation_spans(stream)
        for ch, level in dict.fromkeys((s.channel, s.level) for s in spans):
            mine = [s for s in spans if s.channel == ch and s.level == level]
            out.append({"sensor": sid, "channel": ch, "level": level,
                        "samples": sum(s.samples for s in mine), "of": len(stream),
                        "spans_s": [[round((s.start_ns - t0) / 1e9, 3),
                                     round((s.stop_ns - t0) / 1e9, 3)] for s in mine]})
    return out


def nonfinite_wrench(wrench: Wrench) -> BoolArray:
    """Per F/T sample, whether its force has a NaN or infinite component: n."""
    return np.asarray(~np.isfinite(np.asarray(wrench.force_n)).all(axis=1))


def wrench_notes(wrench: Wrench | None, *, t0_ns: int | None = None) -> list[str]:
    """A warning counting the F/T samples with NaN or infinite force (the ground truth drops
    them), with when the first and last were (seconds from ``t0_ns``)."""
    if wrench is None or len(wrench) == 0:
        return []
    bad = nonfinite_wrench(wrench)
    if not bad.any():
        return []
    f = np.asarray(wrench.force_n)[bad]
    nan = int(np.isnan(f).any(axis=1).sum())
    idx = np.flatnonzero(bad)
    t0 = int(wrench.t_ns[0]) if t0_ns is None else t0_ns
    return [f"warning: wrench {wrench.topic or '(topic)'}: {idx.size} of {len(wrench)} samples "
            f"have a non-finite force ({nan} NaN, {idx.size - nan} infinite) between "
            f"{_seconds(int(wrench.t_ns[idx[0]]), t0)} and {_seconds(int(wrench.t_ns[idx[-1]]), t0)}"
            " s; they are dropped, and tactile samples in the gaps they leave have no ground "
            "truth (a press is not split by them)"]


def quality_notes(recording: Recording, sensors: Iterable[str] | None = None, *,
                  wrench: bool = True, consequence: str = LEFT_OUT) -> list[str]:
    """The warnings a command prints about ``recording``: saturated counts of ``sensors``
    (default every sensor; unknown ids are skipped, the job names them; ``consequence`` says
    what the command does with them) and, with ``wrench``, non-finite F/T samples. Times are
    seconds from the recording's start."""
    t0 = recording.start_ns
    ids = list(recording.sensors) if sensors is None else [s for s in sensors
                                                           if s in recording.sensors]
    notes = [n for sid in ids for n in saturation_notes(recording.sensors[sid], t0_ns=t0,
                                                        consequence=consequence)]
    if wrench:
        notes += wrench_notes(recording.wrench, t0_ns=t0)
    return notes
