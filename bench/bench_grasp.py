"""Speed of the closed-loop grasp simulation, for ``make bench``: simulated time per second of
wall time at the 1 kHz control cycle (target: at least 20x real time), split into the plant +
controller alone and the sensing chain (forward model, pipeline, contact(), estimator)."""

from __future__ import annotations

import time


def bench_grasp(*, duration_s: float = 10.0) -> dict[str, float]:
    """Run ``simulate_grasp_job`` on the sample calibration (both estimators) and the plant
    with a perfect sensor (the plain loop without the BioTac chain)."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.grasp.closed_loop import simulate_grasp_job
    from biotac_calib.grasp.controller import TactileController, gains_for_unit
    from biotac_calib.grasp.plant import Plant
    from biotac_calib.options import SimulateGraspOptions
    from biotac_calib.outputs.sample_calibration import sample_calibration

    cal = load_calibration(sample_calibration())
    out: dict[str, float] = {"simulated_s": duration_s}
    for estimator in ("idw", "learned"):
        opts = SimulateGraspOptions(estimator=estimator, duration_s=duration_s)
        t0 = time.perf_counter()
        run = simulate_grasp_job(cal, opts)
        wall = time.perf_counter() - t0
        out[f"{estimator}_wall_s"] = wall
        out[f"{estimator}_x_real_time"] = duration_s / wall
        out[f"{estimator}_calibration_ok"] = float(run.calibration_ok)
    out["target_x_real_time"] = 20.0
    plant = Plant()
    ctl = TactileController(plant.joints, target=1.0, gains=gains_for_unit(True, 1.0))
    ctl.set_command(0.0)
    n = round(duration_s * 1000)
    t0 = time.perf_counter()
    for _ in range(n):
        plant.step(ctl.update(plant.state.q, plant.state.dq, (False, False), None))
    wall = time.perf_counter() - t0
    out["plant_and_controller_only_x_real_time"] = duration_s / wall
    return out
