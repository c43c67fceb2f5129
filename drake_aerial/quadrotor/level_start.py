"""A level start for the quadrotor baseline from a tilted one (pure math).

A thrust-only base at rest holds the weight only if joint 1's axis u (the base's +-y,
reference.check_planar_arm) is horizontal. A start of base attitude R = Rz(yaw)
Ry(pitch) Rx(roll) has R u vertical by cos(pitch) sin(roll): the level start keeps the
yaw, the pitch (a turn about u, which the baseline's arm and thrust take) and the joints,
sets the roll to 0 (the base turned by -roll about its own x axis), and moves the base
so that the end effector stays where the start had it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.math.jet import rotation_about_axis
from drake_aerial.model.parameters import AerialManipulatorParameters, rotation_from_rpy
from drake_aerial.planning.flatness import arm_geometry


@dataclass(frozen=True)
class LevelStart:
    """The level start (base rpy, base origin in the world) and how far the base turned
    (rad): ``tilt``, the angle of joint 1's axis from horizontal at the given start."""
    rpy: list
    position: list
    tilt: float


def end_effector_offset(parameters: AerialManipulatorParameters, p_BC, joints) -> np.ndarray:
    """The end effector's position from the base-body origin B, in the base frame:
    p_BC (the controller's base frame C in B) + Rot_z1(r1) p_ee(r2..rn) (eq. (13))."""
    joints = np.asarray(joints, float)
    arm = arm_geometry(parameters, joints[1:])
    return np.asarray(p_BC, float) + rotation_about_axis(parameters.z1, joints[0]) @ arm.p_ee


def tilt_of(parameters: AerialManipulatorParameters, R_WB: np.ndarray) -> float:
    """The angle (rad) of joint 1's axis from horizontal at base attitude R_WB."""
    vertical = float(np.asarray(R_WB, float)[2] @ parameters.z1)
    return math.asin(min(1.0, abs(vertical)))


def level_start(parameters: AerialManipulatorParameters, *, rpy, position, joints,
                p_BC=(0.0, 0.0, 0.0)) -> LevelStart:
    """The level start of the module docstring from the start (rpy, base-body origin
    ``position``, ``joints``); ``p_BC``: the controller's base frame C in the base body's
    (its parameters are in C)."""
    R = rotation_from_rpy(rpy)
    level_rpy = [0.0, float(rpy[1]), float(rpy[2])]
    R_level = rotation_from_rpy(level_rpy)
    offset = end_effector_offset(parameters, p_BC, joints)
    moved = np.asarray(position, float) + (R - R_level) @ offset
    return LevelStart(rpy=level_rpy, position=[float(x) for x in moved],
                      tilt=tilt_of(parameters, R))


__all__ = ["LevelStart", "end_effector_offset", "level_start", "tilt_of"]
