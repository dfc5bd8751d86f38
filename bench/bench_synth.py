"""Speed of the synthetic-recording generator, for ``make bench`` (no assertions: figures only)."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path


def bench_synth(*, minutes: float = 45.0, presses: int = 200) -> dict[str, float]:
    """Time writing a five-finger 100 Hz cold start (bag and mcap) and a probe session.

    Args:
        minutes: Cold-start length (the thesis' 45 minutes by default).
        presses: Presses of the probe session.

    Returns:
        Seconds per job, messages per second, and sizes in MB.
    """
    from biotac_calib.sim import scenarios

    out: dict[str, float] = {}
    tmp = Path(tempfile.mkdtemp(prefix="bench-synth-"))
    tag = f"{minutes:g}min"
    try:
        for fmt in ("bag", "mcap"):
            path = tmp / f"coldstart.{fmt}"
            t0 = time.perf_counter()
            res = scenarios.coldstart(path, fmt=fmt, minutes=minutes)
            dt = time.perf_counter() - t0
            n = sum(res.messages.values())
            out[f"synth_coldstart_{tag}_{fmt}_s"] = round(dt, 3)
            out[f"synth_coldstart_{tag}_{fmt}_msgs_per_s"] = round(n / dt, 1)
            out[f"synth_coldstart_{tag}_{fmt}_mb"] = round(path.stat().st_size / 1e6, 1)
            path.unlink()
        path = tmp / "probe.bag"
        t0 = time.perf_counter()
        res = scenarios.probe(path, fmt="bag", presses=presses)
        dt = time.perf_counter() - t0
        out[f"synth_probe_{presses}presses_bag_s"] = round(dt, 3)
        out[f"synth_probe_{presses}presses_bag_msgs_per_s"] = round(
            sum(res.messages.values()) / dt, 1)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


if __name__ == "__main__":
    for key, value in bench_synth().items():
        print(f"{key}: {value}")
