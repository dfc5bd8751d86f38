"""The tactile grasp controller of thesis algorithm 1, for ffj3 and thj5.

Each control cycle (1 kHz) computes the joint efforts from the gripper command, the joint
states and the fingers' tactile state:

* neither finger in contact: position control toward the command (0 = closed, 1 = open, as the
  thesis' action server accepts);
* one finger in contact: that finger's effort is 0 (it stops and waits), the other keeps its
  position control;
* both in contact: force control to the target.

Force control works on the grip force: the two fingertips squeeze one object, so in
equilibrium they press it equally and one grip estimate (the mean of the fingers that have
one) is what is controlled. A reference ramps from the estimate at the moment both touch to the
target (``ramp_per_s``), a PI controller tracks it, and each joint gets the grip force times its
lever (plus viscous damping): the thesis ran one pdc target per finger, which makes the fingers
fight over the object when their pdc gains differ. The controller decides from what a runtime
has, never from the simulation's truth.
"""

from __future__ import annotations

from dataclasses import dataclass

from biotac_calib.grasp.plant import JointParams

PHASES = ("open", "closing", "first_contact", "both_in_contact", "holding")
"""The five phases of fig. 4.4, in order."""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of algorithm 1's two controllers.

    Attributes:
        kp_position: Position control, N m per rad.
        kd_position: Position control, N m s per rad.
        slew_rad_s: The position command moves toward the gripper command at this speed.
        kp_force, ki_force: PI on the grip error, newtons of command per unit of error (unit
            of the target: N or pdc counts) and per unit-second.
        kd_force: Joint damping in force control, N m s per rad.
        ramp_per_s: Reference ramp toward the target, as a fraction of the target per second.
        max_grip_n: Largest grip force the controller commands (N).
    """

    kp_position: float = 1.5
    kd_position: float = 0.04
    slew_rad_s: float = 0.35
    kp_force: float = 0.4
    ki_force: float = 6.0
    kd_force: float = 0.03
    ramp_per_s: float = 1.5
    max_grip_n: float = 6.0


def gains_for_unit(force_mode: bool, target: float) -> ControllerGains:
    """The gains in the target's unit: the force gains per newton, scaled for pdc counts by
    a nominal 100 counts/N (the thesis' pdc target needs no force calibration)."""
    g = ControllerGains()
    if force_mode:
        return g
    scale = 1.0 / 100.0
    return ControllerGains(kp_position=g.kp_position, kd_position=g.kd_position,
                           slew_rad_s=g.slew_rad_s, kp_force=g.kp_force * scale,
                           ki_force=g.ki_force * scale, kd_force=g.kd_force,
                           ramp_per_s=g.ramp_per_s, max_grip_n=g.max_grip_n)


class TactileController:
    """Algorithm 1 with a PI grip-force controller.

    Args:
        joints: ff J3 then th J5.
        target: Grip target in its unit (N, or normalized pdc counts).
        gains: The gains (``gains_for_unit``).
        dt_s: The control cycle.
    """

    def __init__(self, joints: tuple[JointParams, JointParams], *, target: float,
                 gains: ControllerGains, dt_s: float = 0.001) -> None:
        self.joints = joints
        self.target = target
        self.gains = gains
        self.dt_s = dt_s
        self.command = 1.0
        self._q_ref = [j.q_open for j in joints]
        self._integral = 0.0
        self._ref: float | None = None
        self.grip_command_n = 0.0
        self._step = gains.slew_rad_s * dt_s
        self._levers = tuple((1.0 if j.q_closed > j.q_open else -1.0, j.lever_m) for j in joints)

    def set_command(self, position: float) -> None:
        """The gripper command: 0 closed, 1 open (clipped)."""
        self.command = min(1.0, max(0.0, float(position)))

    def _position_effort(self, i: int, q: float, dq: float) -> float:
        j, g = self.joints[i], self.gains
        goal = j.q_closed + self.command * (j.q_open - j.q_closed)
        step = self._step
        ref = self._q_ref[i]
        move = goal - ref
        ref += step if move > step else (-step if move < -step else move)
        self._q_ref[i] = ref
        return g.kp_position * (ref - q) - g.kd_position * dq

    def update(self, q: list[float], dq: list[float], contact: tuple[bool, bool],
               grip: float | None) -> list[float]:
        """The joint efforts (N m, joint coordinates) of this cycle.

        Args:
            q, dq: Joint angles and velocities.
            contact: Each finger's contact() state.
            grip: The grip estimate in the target's unit (None: no estimate yet).
        """
        opening = self.command > 0.5
        if contact[0] and contact[1] and not opening:
            return self._force_efforts(q, dq, grip)
        efforts = [self._position_effort(0, q[0], dq[0]), self._position_effort(1, q[1], dq[1])]
        self._ref, self._integral = None, 0.0
        if opening:
            # an open command releases the object: position control whatever touches
            return efforts
        for i in range(2):
            if contact[i]:
                efforts[i] = 0.0
                self._q_ref[i] = q[i]  # position control resumes from where it stopped
        return efforts

    def _force_efforts(self, q: list[float], dq: list[float], grip: float | None) -> list[float]:
        g, dt = self.gains, self.dt_s
        value = 0.0 if grip is None else grip
        if self._ref is None:
            # bumpless: the command starts at the grip the fingers already apply
            self._ref = min(value, self.target)
            self._integral = value / g.ki_force if g.ki_force > 0 else 0.0
        self._ref = min(self.target, self._ref + g.ramp_per_s * self.target * dt)
        err = self._ref - value
        cmd = g.kp_force * err + g.ki_force * self._integral
        if 0.0 < cmd < g.max_grip_n or (cmd <= 0.0 < err) or (cmd >= g.max_grip_n > 0 > err):
            self._integral += err * dt  # no wind-up against the limits
        grip_n = cmd if 0.0 < cmd < g.max_grip_n else (0.0 if cmd <= 0.0 else g.max_grip_n)
        self.grip_command_n = grip_n
        self._q_ref[0], self._q_ref[1] = q[0], q[1]
        (s0, l0), (s1, l1) = self._levers
        return [s0 * grip_n * l0 - g.kd_force * dq[0], s1 * grip_n * l1 - g.kd_force * dq[1]]
