"""Benchmark of the whole pipeline on a synthetic 45-minute, 100 Hz, five-finger session.

Arrays are built with numpy (no files, ``builders.synthetic_stream``): a
first-order warm-up of tdc, electrodes with a temperature term, noise and a press every half
minute. Target: 10,000x real time (45 min of five fingers in under 0.3 s), and the vectorized
EMA equal to the plain per-sample loop.
"""

from __future__ import annotations

import time

import numpy as np
from builders import synthetic_stream

from biotac_calib.ingest.recording import FINGERS
from biotac_calib.options.pipeline_config import PipelineConfig
from biotac_calib.pipeline.ema_filter import ema, ema_reference
from biotac_calib.pipeline.replay import contact_intervals, replay, replay_all


def bench_pipeline(*, minutes: float = 45.0, repeats: int = 3) -> dict[str, float]:
    """Time the pipeline for five fingers and check the EMA against the per-sample loop.

    Returns:
        ``samples`` per finger, ``recording_s`` (recorded time), ``serial_s`` (one sensor
        after the other) and ``threaded_s`` (``replay_all``, one thread per sensor), best of
        ``repeats`` for five fingers, ``realtime_factor`` (recorded time / threaded time),
        ``serial_realtime_factor``, ``ema_max_abs_diff`` (vectorized
        vs. loop, counts, one finger's 21 channels), ``ema_equal`` (1.0 if within 1e-9),
        ``offset_resets`` and ``contacts`` of the first finger.
    """
    made = [synthetic_stream(f, minutes=minutes, seed=i) for i, f in enumerate(FINGERS)]
    streams = {s.id: s for s, _ in made}
    alphas = {s.id: a for s, a in made}
    config = PipelineConfig()
    serial = threaded = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for sid, s in streams.items():
            replay(s, alpha=alphas[sid], config=config)
        serial = min(serial, time.perf_counter() - t0)
        t0 = time.perf_counter()
        results = replay_all(streams, alphas=alphas, config=config)
        threaded = min(threaded, time.perf_counter() - t0)
    first = results[FINGERS[0]]
    x = np.column_stack([first.temp_electrodes,
                         np.asarray(streams[FINGERS[0]].pdc, np.float64),
                         np.asarray(streams[FINGERS[0]].tdc, np.float64)])
    diff = float(np.max(np.abs(ema(x, config.ema_alpha) - ema_reference(x, config.ema_alpha))))
    n = len(first)
    recorded = n / 100.0
    return {
        "samples": float(n),
        "recording_s": recorded,
        "serial_s": serial,
        "threaded_s": threaded,
        "realtime_factor": recorded / threaded,
        "serial_realtime_factor": recorded / serial,
        "ema_max_abs_diff": diff,
        "ema_equal": 1.0 if diff <= 1e-9 else 0.0,
        "offset_resets": float(first.offset_reset_indices.size),
        "contacts": float(len(contact_intervals(first))),
    }


if __name__ == "__main__":
    for key, value in bench_pipeline().items():
        print(f"{key:>24}: {value:.6g}")
