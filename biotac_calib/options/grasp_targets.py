"""The simulated grasp's target when the caller gives one, the other or neither."""

from __future__ import annotations

from biotac_calib.options.step_options import SimulateGraspOptions


def grasp_targets(target_force_n: float | None, target_pdc: float | None) -> dict[str, float | None]:
    """``SimulateGraspOptions``'s ``target_force_n`` and ``target_pdc``: the force given, else
    the default force unless a pdc target is given (both given: the options refuse them)."""
    default_force = SimulateGraspOptions.target_force_n if target_pdc is None else None
    return {"target_force_n": default_force if target_force_n is None else target_force_n,
            "target_pdc": target_pdc}
