"""The simulated plant of the grasp: the first finger's J3 and the thumb's J5 closing on an
object that lies on a table between them (thesis fig. 4.1).

One dimension carries the grasp: each joint moves its fingertip along the line through the
object (tip travel = lever x joint angle), the object slides along that line against Coulomb
friction with the table, and each fingertip presses the object through the BioTac skin and the
object's own stiffness in series. The joints are rigid bodies with viscous friction and an
effort limit, stepped at the 1 kHz control cycle (semi-implicit Euler: stable for these
stiffnesses, the stiffest contact oscillates at ~30 Hz against a 1 kHz step).

Units: metres, kilograms, seconds, newtons, radians; positions along the grasp line in mm only
where a name says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

GRAVITY = 9.81


@dataclass(frozen=True)
class JointParams:
    """One controlled joint and its finger.

    Attributes:
        name: ``ffj3`` or ``thj5``.
        q_open, q_closed: Joint angles (rad) of the open and the closed gripper command.
        lever_m: Fingertip travel per radian along the grasp line (m/rad).
        inertia: Joint inertia with the finger (kg m^2).
        damping: Viscous friction (N m s/rad).
        friction: Static (Coulomb) friction of the tendon drive (N m): with effort 0 a finger
            stays where it is unless the contact pushes harder than this.
        effort_limit: Largest effort the motor gives (N m).
        gap_m: Distance from the open fingertip to the object's face (m).
        side: +1 when closing moves the tip along +x (ff), -1 otherwise (th).
    """

    name: str
    q_open: float
    q_closed: float
    lever_m: float
    inertia: float
    damping: float
    friction: float
    effort_limit: float
    gap_m: float
    side: int


FF_J3 = JointParams(name="ffj3", q_open=0.0, q_closed=1.2, lever_m=0.085, inertia=3.6e-4,
                    damping=0.012, friction=0.03, effort_limit=0.5, gap_m=0.022, side=1)
"""First finger J3 (knuckle): 85 mm to the fingertip contact, opens at 0, closed at 1.2 rad."""
TH_J5 = JointParams(name="thj5", q_open=-0.6, q_closed=0.6, lever_m=0.075, inertia=3.4e-4,
                    damping=0.012, friction=0.03, effort_limit=0.5, gap_m=0.014, side=-1)
"""Thumb J5 (base): 75 mm to the fingertip contact, closes from -0.6 to 0.6 rad; it starts
nearer the object, so it touches first as in the thesis' fig. 4.4."""


@dataclass(frozen=True)
class ObjectParams:
    """The grasped object.

    Attributes:
        name: ``soft``, ``rigid`` or ``fragile``.
        mass_kg: Mass (its weight loads the table friction).
        stiffness_n_per_m: Stiffness of the object's face (N/m).
        damping_n_s_per_m: Contact damping (N s/m).
        static_friction, kinetic_friction: Coefficients against the table.
        width_m: Distance between the faces the fingertips touch (m).
        break_force_n: A fragile object breaks above this grip force (inf: never).
        temperature_c: Object temperature (the skin cools toward it while touching).
    """

    name: str
    mass_kg: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float
    static_friction: float
    kinetic_friction: float
    width_m: float
    break_force_n: float = math.inf
    temperature_c: float = 23.0


OBJECTS: dict[str, ObjectParams] = {
    "soft": ObjectParams(name="soft", mass_kg=0.12, stiffness_n_per_m=400.0,
                         damping_n_s_per_m=2.0, static_friction=0.6, kinetic_friction=0.45,
                         width_m=0.04),
    "rigid": ObjectParams(name="rigid", mass_kg=0.25, stiffness_n_per_m=20000.0,
                          damping_n_s_per_m=4.0, static_friction=0.5, kinetic_friction=0.4,
                          width_m=0.04),
    "fragile": ObjectParams(name="fragile", mass_kg=0.05, stiffness_n_per_m=1500.0,
                            damping_n_s_per_m=2.0, static_friction=0.5, kinetic_friction=0.35,
                            width_m=0.04, break_force_n=2.5),
}
"""The objects a simulated grasp can hold (``SimulateGraspOptions.object``): a soft foam
block, a rigid box and a light fragile cup."""

SKIN_STIFFNESS_N_PER_M = 1500.0
"""BioTac skin over its fluid (~1.5 N/mm for a fingertip press); in series with the object."""


@dataclass
class PlantState:
    """Joint angles and velocities, object position (m, 0 at the start) and velocity."""

    q: list[float]
    dq: list[float]
    x_obj: float = 0.0
    v_obj: float = 0.0
    broken: bool = False


@dataclass
class Plant:
    """The two joints and the object, stepped at ``dt_s``.

    Attributes:
        joints: ff J3 then th J5.
        obj: The object.
        dt_s: Step (the control cycle).
        state: Current state.
        forces_n: Normal force at each fingertip after the last step (N, >= 0).
    """

    joints: tuple[JointParams, JointParams] = (FF_J3, TH_J5)
    obj: ObjectParams = field(default_factory=lambda: OBJECTS["soft"])
    dt_s: float = 0.001
    state: PlantState = field(init=False)
    forces_n: list[float] = field(init=False)

    def __post_init__(self) -> None:
        self.state = PlantState(q=[j.q_open for j in self.joints], dq=[0.0, 0.0])
        self.forces_n = [0.0, 0.0]
        k_obj, k_skin = self.obj.stiffness_n_per_m, SKIN_STIFFNESS_N_PER_M
        self._k = k_obj * k_skin / (k_obj + k_skin)
        # per joint, unpacked once: the loop runs 1000 times per simulated second
        self._consts = tuple(
            (1.0 if j.q_closed > j.q_open else -1.0, j.lever_m, j.q_open, j.gap_m,
             float(j.side), j.effort_limit, j.friction, j.damping, j.inertia)
            for j in self.joints)
        o = self.obj
        normal = o.mass_kg * GRAVITY
        self._static = o.static_friction * normal
        self._kinetic = o.kinetic_friction * normal

    def penetration_m(self, i: int) -> float:
        """How far fingertip ``i`` is into the object's face (m; negative: a gap)."""
        sign, lever, q_open, gap, side = self._consts[i][:5]
        s = self.state
        # the object moving toward finger i (along -side) closes its gap
        return lever * (s.q[i] - q_open) * sign - gap - side * s.x_obj

    def step(self, efforts: tuple[float, float] | list[float]) -> None:
        """Advance one step with the joint efforts (N m in joint coordinates, as the hand's
        motors take them; clipped to each limit)."""
        s, dt = self.state, self.dt_s
        q, dqs, x_obj, v_obj = s.q, s.dq, s.x_obj, s.v_obj
        k, c_obj = self._k, self.obj.damping_n_s_per_m
        f = [0.0, 0.0]
        for i in (0, 1):
            sign, lever, q_open, gap, side = self._consts[i][:5]
            d = lever * (q[i] - q_open) * sign - gap - side * x_obj
            if d > 0.0:
                force = k * d + c_obj * (lever * dqs[i] * sign - side * v_obj)
                f[i] = force if force > 0.0 else 0.0
        for i in (0, 1):
            sign, lever, _, _, _, limit, friction, damping, inertia = self._consts[i]
            tau = efforts[i]
            tau = limit if tau > limit else (-limit if tau < -limit else tau)
            # the contact pushes the fingertip back: torque = force x lever against closing
            drive = tau - sign * f[i] * lever
            dq = dqs[i]
            if dq == 0.0 and -friction <= drive <= friction:
                continue  # the drive's static friction holds the joint
            direction = math.copysign(1.0, dq if dq != 0.0 else drive)
            dq += (drive - damping * dq - direction * friction) / inertia * dt
            dq = 0.0 if dq * direction < 0.0 else dq  # friction stops, never reverses
            dqs[i] = dq
            q[i] += dq * dt
        # ff pushes the object along +x (its side), th along -x
        net = self._consts[0][4] * f[0] + self._consts[1][4] * f[1]
        o = self.obj
        if not (v_obj == 0.0 and -self._static <= net <= self._static):
            direction = math.copysign(1.0, v_obj if v_obj != 0.0 else net)
            v = v_obj + (net - direction * self._kinetic) / o.mass_kg * dt
            # friction stops the object; it does not push it back
            s.v_obj = 0.0 if v * direction < 0.0 else v
            s.x_obj += s.v_obj * dt
        if f[0] > o.break_force_n and f[1] > o.break_force_n:
            s.broken = True
        self.forces_n = f
