"""Benchmark of the exponent sweep: 50 exponents x 2 methods over 100,000 samples.

Target: under 2 s. The plain way (float64 ``|e| ** n`` per exponent and method, then the
weighted average, the projection and the distance) is timed on a slice of the grid and scaled,
and its mean errors are compared with the fast path's.
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt
from builders import synthetic_presses

from biotac_calib.core.geometry import ELECTRODE_POSITIONS_MM, project_to_surface
from biotac_calib.fit.exponent import exponent_grid, sweep_exponent


def _plain_mean_errors(e: npt.NDArray[np.float64], truth: npt.NDArray[np.float64],
                       exponents: npt.NDArray[np.float64]) -> dict[str, npt.NDArray[np.float64]]:
    out: dict[str, list[float]] = {"original": [], "improved": []}
    neg = np.where(e < 0, -e, 0.0)
    a = np.abs(e)
    for n in exponents:
        for name, base in (("original", a), ("improved", neg)):
            w = base**n
            c = project_to_surface((w @ ELECTRODE_POSITIONS_MM) / w.sum(axis=1, keepdims=True))
            out[name].append(float(np.linalg.norm(c - truth, axis=1).mean()))
    return {k: np.asarray(v) for k, v in out.items()}


def bench_sweep(*, n: int = 100_000, repeats: int = 3) -> dict[str, float]:
    """Time the full sweep (50 exponents, 2 methods, held-out folds) over ``n`` samples.

    Returns:
        ``samples``, ``exponents``, ``sweep_s`` (best of ``repeats``), ``target_s`` (2.0),
        ``plain_s`` (float64 pow per exponent, extrapolated from 5 exponents),
        ``speedup``, ``max_mean_diff_mm`` (fast vs. plain mean error, those 5 exponents),
        ``best_n_original`` and ``best_n_improved``.
    """
    e, truth, press = synthetic_presses(n)
    grid = exponent_grid(0.1, 5.0, 0.1)
    best = float("inf")
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = sweep_exponent(e, truth, press, exponents=grid)
        best = min(best, time.perf_counter() - t0)
    assert res is not None
    pick = np.arange(0, grid.size, 10)
    t0 = time.perf_counter()
    plain = _plain_mean_errors(e, truth, grid[pick])
    plain_s = (time.perf_counter() - t0) * grid.size / pick.size
    # The sweep scores only samples where both methods are defined; compare on those.
    m = res.scored_mask
    plain_m = _plain_mean_errors(e[m], truth[m], grid[pick])
    diff = max(float(np.max(np.abs(plain_m[k] - res.methods[k].mean_mm[pick])))
               for k in plain)
    del plain
    return {
        "samples": float(n),
        "exponents": float(grid.size),
        "sweep_s": best,
        "target_s": 2.0,
        "plain_s": plain_s,
        "speedup": plain_s / best,
        "max_mean_diff_mm": diff,
        "best_n_original": res.methods["original"].best_n,
        "best_n_improved": res.methods["improved"].best_n,
    }


if __name__ == "__main__":
    for key, value in bench_sweep().items():
        print(f"{key:>20}: {value:.6g}")
