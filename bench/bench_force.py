"""Benchmark of the force half: fit-pdc + fit-electrodes (3 methods) + fit-learned + evaluate
(5 press folds, every model refitted per fold) on about 100,000 contact samples.

Target: under 5 s together. The samples come from a synthetic probe session (cached in the
bench folder) so every fit sees realistic data. The plain way of eq. 3.14 (a Python loop over
the samples, the 3 nearest electrodes found per sample) is timed on a slice and scaled.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CACHE = Path(os.environ.get("BIOTAC_CALIB_BENCH_DIR", REPO / "reports" / "bench-cache"))


def probe_samples_100k(presses: int = 560) -> Any:
    """ProbeSamples of a cached synthetic probe session of ``presses`` presses."""
    from biotac_calib.fit.probe_samples import probe_samples
    from biotac_calib.groundtruth import load_rig
    from biotac_calib.ingest import read_recording
    from biotac_calib.sim.scenarios import probe

    path = CACHE / f"force-probe-{presses}.bag"
    rig = path.with_name(path.stem + ".rig.yaml")
    if not path.exists() or not rig.exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        probe(path, fmt="bag", presses=presses, seed=0)
    return probe_samples(read_recording([path]), load_rig(rig), min_force_n=0.1)


def _plain_idw(pdc: np.ndarray, contact: np.ndarray, slope: np.ndarray, icpt: np.ndarray,
               knee: float) -> np.ndarray:
    from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM

    out = np.empty(pdc.size)
    for i in range(pdc.size):
        d = np.linalg.norm(ELECTRODE_SURFACE_MM - contact[i], axis=1)
        near = np.argsort(d)[:3]
        f = np.clip(slope[near] * pdc[i] + icpt[near], 0.0, knee)
        out[i] = f[0] if d[near[0]] == 0 else float(np.sum(f / d[near]) / np.sum(1 / d[near]))
    return out


def bench_force() -> dict[str, float]:
    """Time each fit and the 5-fold evaluation; figures: seconds, samples, speedup of eq. 3.14."""
    from biotac_calib.estimators.force_idw import normal_force_idw
    from biotac_calib.fit.electrode_fit import fit_electrodes
    from biotac_calib.fit.learned_ridge import fit_learned
    from biotac_calib.fit.pdc_fit import fit_pdc, pdc_section
    from biotac_calib.jobs.evaluate_job import evaluate_samples
    from biotac_calib.options import EvaluateOptions, LearnedOptions

    samples = probe_samples_100k()
    out: dict[str, float] = {"samples": float(len(samples))}
    t0 = time.perf_counter()
    section = pdc_section(fit_pdc(samples))
    out["fit_pdc_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for method in ("absolute", "partial", "minimum"):
        fit_electrodes(samples, method=method)
    out["fit_electrodes_3_methods_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit_learned(samples, LearnedOptions())
    out["fit_learned_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    run = evaluate_samples(samples, None, EvaluateOptions())
    out["evaluate_5_folds_s"] = time.perf_counter() - t0
    out["total_s"] = (out["fit_pdc_s"] + out["fit_electrodes_3_methods_s"] + out["fit_learned_s"]
                      + out["evaluate_5_folds_s"])
    out["target_s"] = 5.0
    t0 = time.perf_counter()
    fast = normal_force_idw(samples.pdc, samples.contact_mm, section)
    fast_s = time.perf_counter() - t0
    k = 2000
    slope = np.asarray(section["newtons_per_count"], float)
    icpt = np.asarray(section["intercept_newton"], float)
    t0 = time.perf_counter()
    plain = _plain_idw(samples.pdc[:k], samples.contact_mm[:k], slope, icpt,
                       float(section["linear_max_newton"]))
    plain_s = (time.perf_counter() - t0) * len(samples) / k
    out["idw_fast_s"] = fast_s
    out["idw_plain_s"] = plain_s
    out["idw_speedup"] = plain_s / max(fast_s, 1e-9)
    out["idw_max_diff_n"] = float(np.nanmax(np.abs(plain - fast[:k])))
    out["heldout_idw_true_mean_abs_error_n"] = float(
        run.metrics["force"]["idw_true_contact"]["mean_abs_error_n"])
    for name in ("learned", "plain_ridge"):  # the learned force against its plain baseline
        for stat in ("mean", "median"):
            out[f"heldout_{name}_{stat}_abs_error_n"] = float(
                run.metrics["force"][name][f"{stat}_abs_error_n"])
    return out
