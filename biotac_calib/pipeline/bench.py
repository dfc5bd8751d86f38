"""Synthetic sensor streams for tests and ``make bench`` (``bench/bench_pipeline.py``).

``synthetic_stream``: arrays built with numpy (no files), a first-order warm-up of tdc,
electrodes with a temperature term, noise and a press every half minute.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from biotac_calib.ingest.recording import SensorStream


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
