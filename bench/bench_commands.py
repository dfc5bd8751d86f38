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
        t_cmd, t_plain = alternate(lambda argv=argv: _command(argv),
                                   lambda: plain_rosbags(path))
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
