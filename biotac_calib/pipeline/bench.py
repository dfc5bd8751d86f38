"""Benchmark of the whole pipeline on a synthetic 45-minute, 100 Hz, five-finger session.

Arrays are built with numpy (no files): a first-order warm-up of tdc, electrodes with a
temperature term, noise and a press every half minute. Target: 10,000x real time (45 min of
five fingers in under 0.3 s), and the vectorized EMA equal to the plain per-sample loop.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt

from biotac_calib.ingest.recording import FINGERS, SensorStream
from biotac_calib.pipeline.config import PipelineConfig
from biotac_calib.pipeline.filter import ema, ema_reference
from biotac_calib.pipeline.replay import replay, replay_all


def stream_from_arrays(
    electrodes: npt.ArrayLike,
    pdc: npt.ArrayLike,
    tdc: npt.ArrayLike,
    *,
    t_ns: npt.ArrayLike | None = None,
    sensor_id: str = "ff",
    rate_hz: float = 100.0,
) -> SensorStream:
    """A SensorStream from count arrays (rounded to int16; tac and pac zero), for tests/benches.

    Args:
        electrodes: n x k counts.
        pdc: n counts.
        tdc: n counts.
        t_ns: Sample times (default: ``rate_hz`` from 0).
        sensor_id: Sensor id.
        rate_hz: Rate of the default times.
    """
    e = np.rint(np.asarray(electrodes, np.float64)).astype(np.int16)
    n = e.shape[0]
    t = (np.arange(n, dtype=np.int64) * round(1e9 / rate_hz) if t_ns is None
         else np.asarray(t_ns, np.int64))
    z = np.zeros(n, np.int16)
    return SensorStream(
        id=sensor_id, topic="/rh/tactile", msgtype="sr_robot_msgs/msg/BiotacAll", t_ns=t.copy(),
        electrodes=e, pdc=np.rint(np.asarray(pdc, np.float64)).astype(np.int16),
        tdc=np.rint(np.asarray(tdc, np.float64)).astype(np.int16), tac=z, pac0=z.copy(),
        pac1=z.copy(), pac_values=np.zeros(0, np.int16), pac_offsets=np.zeros(n + 1, np.int64),
    )


def synthetic_stream(
    sensor_id: str, *, minutes: float = 45.0, rate_hz: float = 100.0, seed: int = 0
) -> tuple[SensorStream, np.ndarray]:
    """A warm-up with presses, as a SensorStream; returns (stream, generating alpha)."""
    rng = np.random.default_rng(seed)
    n = int(minutes * 60 * rate_hz)
    t_s = np.arange(n) / rate_hz
    tdc = 1182.0 + 590.0 * (1.0 - np.exp(-t_s / 300.0)) + rng.normal(0, 0.5, n)
    alpha = rng.uniform(0.1, 0.9, 19)
    base = rng.uniform(2800, 3600, 19)
    press = ((t_s % 30.0) > 20.0) & ((t_s % 30.0) < 24.0)
    depth = rng.uniform(50, 300, 19)
    e = base + np.multiply.outer(tdc, alpha) - np.multiply.outer(press, depth)
    e += rng.normal(0, 1.0, e.shape)
    pdc = 850.0 + 120.0 * press + rng.normal(0, 0.7, n)
    return stream_from_arrays(e, pdc, tdc, sensor_id=sensor_id, rate_hz=rate_hz), alpha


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
    from biotac_calib.pipeline.replay import contact_intervals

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
