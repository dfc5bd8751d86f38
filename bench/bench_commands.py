"""``make bench`` commands: whole commands against the plain rosbags loop, timed alternately.

The plain loop is AnyReader + deserialize + numpy copy of every message (``bench.plain_rosbags``
for the tactile stream, ``plain_read`` for every topic). Each figure is the median of
``ROUNDS`` alternating runs (command, loop, command, ...), so a busy machine slows both sides
alike. The commands run in this process through ``main`` (imports already warm).
"""

from __future__ import annotations

import contextlib
import io
import statistics
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

ROUNDS = 3


def plain_read(paths: list[Path]) -> int:
    """Every message of every recording deserialized (the least work that reads them all)."""
    from rosbags.highlevel import AnyReader

    n = 0
    for path in paths:
        with AnyReader([path]) as reader:
            for conn, _, raw in reader.messages():
                reader.deserialize(raw, conn.msgtype)
                n += 1
    return n


def _command(argv: list[str]) -> None:
    from biotac_calib_cli.app import main

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    if code != 0:
        raise RuntimeError(f"biotac-calib {' '.join(argv)} exited {code}")


def alternate(work: Callable[[], Any], plain: Callable[[], Any]) -> tuple[float, float]:
    """Median seconds of ``work`` and of ``plain`` over alternating rounds (after one warm-up
    of ``work``)."""
    work()
    a, b = [], []
    for _ in range(ROUNDS):
        t = time.perf_counter()
        work()
        a.append(time.perf_counter() - t)
        t = time.perf_counter()
        plain()
        b.append(time.perf_counter() - t)
    return statistics.median(a), statistics.median(b)


def cold_hour(cache: Path) -> Path:
    """A 60-minute five-finger cold start (360,000 messages), generated once."""
    path = cache / "cold60.bag"
    if not path.exists():
        _command(["synth", "coldstart", "-o", str(path), "--minutes", "60", "--seed", "5"])
    return path


def bench_commands(cache: Path) -> None:
    from bench import plain_rosbags
    from biotac_calib.sim.builtin import sample_recording

    path = cold_hour(cache)
    out = cache / "out"
    out.mkdir(exist_ok=True)
    print(f"== commands against the plain rosbags loop (median of {ROUNDS}, alternating) ==")
    size = path.stat().st_size
    for name, argv, target in (
            ("export", ["export", str(path), "-o", str(out / "export.parquet")], 10.0),
            ("replay (default outputs)", ["replay", str(path), "-o", str(out / "replay.parquet")],
             5.0),
            ("replay -o OUT.mcap", ["replay", str(path), "-o", str(out / "replay.mcap")], None)):
        t_cmd, t_plain = alternate(partial(_command, argv), partial(plain_rosbags, path))
        written = Path(argv[-1]).stat().st_size
        goal = f" (target >= {target:g}x)" if target else ""
        print(f"{name}: {t_cmd:.2f} s, plain loop {t_plain:.2f} s, ratio {t_plain / t_cmd:.1f}x"
              f"{goal}; output {written / 1e6:.0f} MB, recording {size / 1e6:.0f} MB")
    samples = [sample_recording(k) for k in ("coldstart", "probe", "grasp")]
    rep = out / "report"
    t_rep, t_read = alternate(
        lambda: _command(["report", "-o", str(rep), "--force", "--jobs", "2"]),
        lambda: plain_read(samples))
    print(f"report on the built-in samples (--jobs 2): {t_rep:.1f} s, plain read of its "
          f"recordings {t_read:.1f} s, {t_rep / t_read:.2f}x the read (target <= 2x)")


CAMERA_PROBE = """
import sys, time
from biotac_calib.ingest.images import FrameCounts
from biotac_calib.ingest.tags import tag_poses_from_camera
t = time.perf_counter()
counts = FrameCounts()
tags = tag_poses_from_camera([sys.argv[1]], camera_info_topic="/camera/camera_info",
                             tag_size_m=0.04, family="36h11", counts=counts)
# VmHWM, not ru_maxrss: Linux keeps ru_maxrss across exec, so it would be the parent's
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(counts.used, time.perf_counter() - t, hwm)
"""


def bench_camera_memory(cache: Path) -> None:
    """Tag detection in camera images of recordings 1x, 4x and 16x as long: peak RSS of a fresh
    process each (memory must stay flat: frames are streamed), time per frame."""
    import subprocess
    import sys

    from builders import write_camera_recording

    print("== camera images: tags detected in 640x480 mono8 frames at 30 Hz, fresh process ==")
    base = None
    for mult in (1, 4, 16):
        path = cache / f"camera_x{mult}.mcap"
        if not path.exists():
            write_camera_recording(path, fmt="mcap", seconds=2.5 * mult)
        res = subprocess.run([sys.executable, "-c", CAMERA_PROBE, str(path)], check=True,
                             capture_output=True, text=True)
        frames, seconds, rss_kb = res.stdout.split()
        rss = int(rss_kb) / 1024
        base = base or rss
        print(f"{mult:>2}x: {int(frames):>5} frames, recording {path.stat().st_size / 1e6:6.0f} MB, "
              f"{1000 * float(seconds) / int(frames):5.1f} ms a frame, peak RSS {rss:6.0f} MB "
              f"({rss / base:.2f}x the 1x run)")
