"""``make bench``: speed and memory figures, each against the plain way of doing the same work.

Figures are printed, not asserted: unit tests never time anything. Recordings are generated
into a cache folder on first use (``$BIOTAC_CALIB_BENCH_DIR`` or ``reports/bench-cache``).
``python bench/bench.py [ingest] [memory] [pipeline] [sweep] [force] [grasp] [commands]
[camera] [synth]`` runs some (default all); all but the first two live beside this script
(``bench_pipeline.py``, ``bench_sweep.py``, ``bench_force.py``, ``bench_grasp.py``,
``bench_commands.py`` for commands and camera, ``bench_synth.py``).
"""

from __future__ import annotations

import gc
import os
import sys
import time
import tracemalloc
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from biotac_calib.ingest.recording import FINGERS

REPO = Path(__file__).resolve().parents[1]
CACHE = Path(os.environ.get("BIOTAC_CALIB_BENCH_DIR", REPO / "reports" / "bench-cache"))


def write_tactile(path: Path, *, fmt: str, n: int, seed: int = 0) -> Path:
    """A 5-finger ``BiotacAll`` recording of ``n`` messages at 100 Hz (cached)."""
    if path.exists():
        return path
    from biotac_calib.ingest.recording_writer import RecordingWriter

    rng = np.random.default_rng(seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    t0 = 1_700_000_000_000_000_000
    with RecordingWriter(path, fmt=fmt) as w:
        w.add_topic("/rh/tactile", "sr_robot_msgs/msg/BiotacAll")
        biotac = w.typestore.types["sr_robot_msgs/msg/Biotac"]
        msg_all = w.typestore.types["sr_robot_msgs/msg/BiotacAll"]
        electrodes = rng.integers(0, 4096, (n, 5, 19)).astype(np.int16)
        scalars = rng.integers(0, 4096, (n, 5, 5)).astype(np.int16)
        pac = rng.integers(0, 4096, (n, 5, 20)).astype(np.int16)
        for i in range(n):
            t = t0 + i * 10_000_000
            tactiles = [biotac(pac0=int(scalars[i, k, 0]), pac1=int(scalars[i, k, 1]), pac=pac[i, k],
                               pdc=int(scalars[i, k, 2]), tac=int(scalars[i, k, 3]),
                               tdc=int(scalars[i, k, 4]), electrodes=electrodes[i, k])
                        for k in range(5)]
            w.write("/rh/tactile", t, msg_all(header=w.header(t, "rh_palm", i), tactiles=tactiles))
    return path


def plain_rosbags(path: Path) -> dict[str, dict[str, np.ndarray]]:
    """The reference: AnyReader.messages() + deserialize() + copying fields into numpy."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == "/rh/tactile"]
        n = sum(c.msgcount for c in conns)
        out: dict[str, dict[str, np.ndarray]]
        out = {f: {"t_ns": np.empty(n, np.int64), "electrodes": np.empty((n, 19), np.int16),
                   "pdc": np.empty(n, np.int16), "tdc": np.empty(n, np.int16),
                   "tac": np.empty(n, np.int16), "pac0": np.empty(n, np.int16),
                   "pac1": np.empty(n, np.int16), "pac": np.empty((n, 20), np.int16)} for f in FINGERS}
        for i, (conn, _, raw) in enumerate(reader.messages(connections=conns)):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            for k, f in enumerate(FINGERS):
                tac = msg.tactiles[k]
                o = out[f]
                o["t_ns"][i] = t
                o["electrodes"][i] = tac.electrodes
                o["pdc"][i], o["tdc"][i], o["tac"][i] = tac.pdc, tac.tdc, tac.tac
                o["pac0"][i], o["pac1"][i] = tac.pac0, tac.pac1
                o["pac"][i] = tac.pac
    return out


def timed(fn: Callable[[], Any], repeat: int = 1) -> tuple[float, Any]:
    best, result = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        t = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t)
    return best, result


def bench_ingest() -> None:
    from biotac_calib.ingest import read_recording

    n = 100_000
    print(f"== ingest: {n:,} BiotacAll messages, 5 fingers ==")
    for fmt, name in (("bag", "ingest100k.bag"), ("mcap", "ingest100k.mcap")):
        path = write_tactile(CACHE / name, fmt=fmt, n=n)
        t_plain, ref = timed(partial(plain_rosbags, path))
        t_fast, rec = timed(partial(read_recording, [path]), repeat=3)
        identical = all(
            np.array_equal(rec.sensors[f].t_ns, ref[f]["t_ns"])
            and np.array_equal(rec.sensors[f].electrodes, ref[f]["electrodes"])
            and all(np.array_equal(getattr(rec.sensors[f], k), ref[f][k])
                    for k in ("pdc", "tdc", "tac", "pac0", "pac1"))
            and np.array_equal(rec.sensors[f].pac, ref[f]["pac"])
            for f in FINGERS
        )
        print(f"{fmt:>5}: plain rosbags loop {n / t_plain:>10,.0f} msg/s ({t_plain:6.2f} s)   "
              f"biotac-calib {n / t_fast:>10,.0f} msg/s ({t_fast:6.3f} s)   "
              f"ratio {t_plain / t_fast:5.1f}x (target >= 20x)   identical: {identical}")


def bench_memory() -> None:
    from biotac_calib.ingest import read_recording

    n = 360_000  # one hour at 100 Hz
    print("== memory: 1-hour 5-finger 100 Hz recording (360,000 messages) ==")
    path = write_tactile(CACHE / "hour.bag", fmt="bag", n=n, seed=1)
    gc.collect()
    tracemalloc.start()
    rec = read_recording([path])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    held = sum(a.nbytes for s in rec.sensors.values() for a in (
        s.t_ns, s.electrodes, s.pdc, s.tdc, s.tac, s.pac0, s.pac1, s.pac_values, s.pac_offsets))
    print(f"file {path.stat().st_size / 1e6:.0f} MB   held {held / 1e6:.0f} MB   "
          f"peak while reading {peak / 1e6:.0f} MB (target well under 1 GB)")


def print_figures(label: str, fn: Callable[[], dict[str, Any]]) -> None:
    print(f"== {label} ==")
    for key, value in fn().items():
        print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")


def main() -> int:
    which = set(sys.argv[1:])
    # The CPU-bound figures first: after the ingest runs the process holds a few hundred MB
    # of freed arrays, and the threaded pipeline then measures page faults, not the pipeline.
    if not which or "pipeline" in which:
        from bench_pipeline import bench_pipeline

        print_figures("pipeline: 5 fingers, 45 min at 100 Hz", bench_pipeline)
    if not which or "sweep" in which:
        from bench_sweep import bench_sweep

        print_figures("sweep-exponent: 50 exponents x 2 methods, 100,000 samples", bench_sweep)
    if not which or "force" in which:
        from bench_force import bench_force

        print_figures("force: fit-pdc + fit-electrodes + fit-learned + evaluate (5 folds), "
                      "~100,000 contact samples", bench_force)
    if not which or "grasp" in which:
        from bench_grasp import bench_grasp

        print_figures("simulate-grasp: closed loop at 1 kHz, 10 s simulated", bench_grasp)
    if not which or "ingest" in which:
        bench_ingest()
    if not which or "memory" in which:
        bench_memory()
    if not which or "commands" in which:
        from bench_commands import bench_commands

        bench_commands(CACHE)
    if not which or "camera" in which:
        from bench_commands import bench_camera_memory

        bench_camera_memory(CACHE)
    if not which or "synth" in which:
        from bench_synth import bench_synth

        print_figures("synth: 45-minute 5-finger cold start", bench_synth)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
