"""What ``inspect`` reports about a recording, as plain JSON-ready data."""

from __future__ import annotations

from typing import Any

import numpy as np

from biotac_calib.ingest.recording import Recording

GAP_FACTOR = 3.0
"""A gap is a step between samples longer than this many median periods."""


def _rate(t_ns: np.ndarray) -> float:
    span = (float(t_ns[-1]) - float(t_ns[0])) / 1e9 if t_ns.size > 1 else 0.0
    return round((t_ns.size - 1) / span, 3) if span > 0 else 0.0


def find_gaps(t_ns: np.ndarray, *, factor: float = GAP_FACTOR) -> list[tuple[int, float]]:
    """Sample gaps: (index of the sample after the gap, gap length in s)."""
    if t_ns.size < 3:
        return []
    dt = np.diff(t_ns).astype(np.float64)
    median = float(np.median(dt))
    if median <= 0:
        return []
    idx = np.flatnonzero(dt > factor * median)
    return [(int(i) + 1, float(dt[i]) / 1e9) for i in idx]


def summarize(rec: Recording) -> dict[str, Any]:
    """Summary of ``rec`` for ``inspect``: sources, topics, sensors, wrench, tags, gaps, the
    time source each topic's times come from (``time_source``: the one used, ``mixed`` when
    topics differ) and the messages read, used and skipped."""
    start = rec.start_ns
    ends = [int(s.t_ns[-1]) for s in rec.sensors.values() if len(s)]
    ends += [t.last_ns for t in rec.topics if t.count]
    duration = (max(ends) - min([start, *[t.first_ns for t in rec.topics if t.count]])) / 1e9 if ends else 0.0
    gaps: list[dict[str, Any]] = []
    seen_topics: set[str] = set()
    for stream in rec.sensors.values():
        if stream.topic in seen_topics:
            continue
        seen_topics.add(stream.topic)
        for i, length in find_gaps(stream.t_ns):
            gaps.append({"topic": stream.topic, "at_s": round((int(stream.t_ns[i - 1]) - start) / 1e9, 6),
                         "duration_s": round(length, 6)})
    return {
        "sources": [{"path": str(s.path), "container": s.container, "size_bytes": s.size}
                    for s in rec.sources],
        "duration_s": round(duration, 6),
        "time_source": rec.time_source_used,
        "time_source_requested": rec.time_source,
        "time_sources": dict(sorted(rec.time_sources.items())),
        "topics": [{"name": t.name, "type": t.msgtype, "count": t.count, "rate_hz": round(t.rate_hz, 3)}
                   for t in rec.topics],
        "sensors": [{"id": s.id, "topic": s.topic, "count": len(s), "rate_hz": _rate(s.t_ns),
                     "electrodes": s.n_electrodes, "serial": s.serial}
                    for s in rec.sensors.values()],
        "unplugged": list(rec.unplugged),
        "wrench": None if rec.wrench is None else {
            "topic": rec.wrench.topic, "frame_id": rec.wrench.frame_id, "count": len(rec.wrench),
            "rate_hz": _rate(rec.wrench.t_ns)},
        "tags": {str(k): {"count": len(v), "rate_hz": _rate(v.t_ns), "frame_id": v.frame_id}
                 for k, v in sorted(rec.tags.items())},
        "gaps": gaps,
        "warnings": list(rec.warnings),
        "decoded": {"bulk": rec.decoded_fast, "generic": rec.decoded_generic},
        "messages": rec.counts.as_dict(),
    }
