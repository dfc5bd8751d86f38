"""The grasp plant and algorithm 1, without sensors: hand-computed contact and friction cases,
and the controller's three branches."""

from __future__ import annotations

import dataclasses

import pytest

from biotac_calib.grasp.controller import ControllerGains, TactileController, gains_for_unit
from biotac_calib.grasp.plant import (
    FF_J3,
    GRAVITY,
    OBJECTS,
    SKIN_STIFFNESS_N_PER_M,
    TH_J5,
    Plant,
)


def _at_penetration(plant: Plant, i: int, depth_m: float) -> None:
    """Put fingertip ``i`` ``depth_m`` into the object's face, at rest."""
    j = plant.joints[i]
    plant.state.q[i] = j.q_open + (j.gap_m + depth_m) / j.lever_m


def test_contact_force_is_skin_and_object_in_series() -> None:
    plant = Plant(obj=OBJECTS["soft"])
    _at_penetration(plant, 0, 0.001)
    k_obj = OBJECTS["soft"].stiffness_n_per_m
    expected = 0.001 * k_obj * SKIN_STIFFNESS_N_PER_M / (k_obj + SKIN_STIFFNESS_N_PER_M)
    # holding effort exactly balances the contact: nothing moves in one step
    plant.step([expected * FF_J3.lever_m, 0.0])
    assert plant.forces_n[0] == pytest.approx(expected, rel=1e-9)
    assert plant.forces_n[1] == 0.0


def test_object_sticks_below_static_friction_and_slides_above() -> None:
    obj = OBJECTS["soft"]
    limit = obj.static_friction * obj.mass_kg * GRAVITY
    for depth, moves in ((0.8 * limit, False), (1.5 * limit, True)):
        plant = Plant(obj=obj)
        k = obj.stiffness_n_per_m * SKIN_STIFFNESS_N_PER_M / (obj.stiffness_n_per_m
                                                               + SKIN_STIFFNESS_N_PER_M)
        _at_penetration(plant, 0, depth / k)
        for _ in range(50):
            # the finger holds its angle by an effort equal to the reaction
            plant.step([plant.forces_n[0] * FF_J3.lever_m if plant.forces_n[0] else
                        depth * FF_J3.lever_m, 0.0])
        assert (abs(plant.state.x_obj) > 1e-6) is moves


def test_a_finger_with_zero_effort_is_held_by_its_drive_friction() -> None:
    plant = Plant(obj=OBJECTS["rigid"])
    # a light touch (0.2 N at 75 mm = 0.015 N m < the 0.03 N m drive friction)
    obj = OBJECTS["rigid"]
    k = obj.stiffness_n_per_m * SKIN_STIFFNESS_N_PER_M / (obj.stiffness_n_per_m
                                                           + SKIN_STIFFNESS_N_PER_M)
    _at_penetration(plant, 1, 0.2 / k)
    q0 = plant.state.q[1]
    for _ in range(200):
        plant.step([0.0, 0.0])
    assert plant.state.q[1] == q0 and plant.forces_n[1] == pytest.approx(0.2, rel=1e-6)


def test_algorithm_1_branches() -> None:
    ctl = TactileController((FF_J3, TH_J5), target=1.0, gains=ControllerGains())
    ctl.set_command(0.0)
    q = [FF_J3.q_open, TH_J5.q_open]
    free = ctl.update(q, [0.0, 0.0], (False, False), None)
    assert free[0] > 0 and free[1] > 0  # both close under position control
    one = ctl.update(q, [0.0, 0.0], (False, True), 0.3)
    assert one[1] == 0.0 and one[0] > 0  # the thumb touched: it stops, the finger closes on
    both = ctl.update(q, [0.0, 0.0], (True, True), 0.3)
    # bumpless: the grip command starts at the estimate, then ramps toward the target
    assert ctl.grip_command_n == pytest.approx(0.3, abs=0.01)
    assert both[0] == pytest.approx(ctl.grip_command_n * FF_J3.lever_m)
    assert both[1] == pytest.approx(ctl.grip_command_n * TH_J5.lever_m)
    for _ in range(3000):
        ctl.update(q, [0.0, 0.0], (True, True), 0.3)
    # the estimate stays low, so the integrator drives the command up to its limit
    assert ctl.grip_command_n == ControllerGains().max_grip_n


def test_open_command_drives_back_to_open() -> None:
    ctl = TactileController((FF_J3, TH_J5), target=1.0, gains=ControllerGains())
    ctl.set_command(1.0)
    e = ctl.update([0.5, 0.2], [0.0, 0.0], (False, False), None)
    assert e[0] < 0 and e[1] < 0


def test_pdc_gains_are_scaled_per_count() -> None:
    g = gains_for_unit(False, 150.0)
    base = ControllerGains()
    assert g.kp_force == pytest.approx(base.kp_force / 100.0)
    assert dataclasses.replace(g, kp_force=base.kp_force, ki_force=base.ki_force) == base
